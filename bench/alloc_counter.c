/* LD_PRELOAD allocation counter: how many malloc/calloc/realloc calls each thread makes once the
 * process is in its steady state (from EXO_ALLOC_SKIP_S seconds after start, default 3, for
 * EXO_ALLOC_WINDOW_S seconds, default until exit), printed per thread name at exit. Used to check that the 1 kHz path allocates nothing:
 *   EXO_ALLOC_SKIP_S=3 LD_PRELOAD=build/bench/libexo_alloc_counter.so build/bin/exo-sim ...
 * Not a test: a measuring tool (bench/README.md). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define MAX_THREADS 128
static struct { pid_t tid; char name[16]; atomic_ulong count; } threads[MAX_THREADS];
static atomic_int nthreads;
static double start_s = -1, skip_s = 3, window_s = 1e9;
static void* (*real_malloc)(size_t);
static void* (*real_calloc)(size_t, size_t);
static void* (*real_realloc)(void*, size_t);
static __thread int slot = -1;
static __thread int busy;
static char bootstrap[1 << 16];
static size_t bootstrap_used;

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void count(void) {
  if (busy || start_s < 0) return;
  const double t = now_s() - start_s;
  if (t < skip_s || t > skip_s + window_s) return;
  busy = 1;
  if (slot < 0) {
    int i = atomic_fetch_add(&nthreads, 1);
    if (i < MAX_THREADS) {
      slot = i;
      threads[i].tid = gettid();
      pthread_getname_np(pthread_self(), threads[i].name, sizeof threads[i].name);
    }
  }
  if (slot >= 0 && slot < MAX_THREADS) atomic_fetch_add(&threads[slot].count, 1);
  busy = 0;
}

static int resolving;
static void resolve(void) {
  if (real_malloc || resolving) return;
  resolving = 1;  /* dlsym may allocate: those calls are served from the bootstrap buffer */
  real_malloc = dlsym(RTLD_NEXT, "malloc");
  real_calloc = dlsym(RTLD_NEXT, "calloc");
  real_realloc = dlsym(RTLD_NEXT, "realloc");
  resolving = 0;
}

static void* bootstrap_alloc(size_t n) {
  void* p = bootstrap + bootstrap_used;
  bootstrap_used += (n + 15) & ~(size_t)15;
  if (bootstrap_used > sizeof bootstrap) abort();
  return p;
}

__attribute__((constructor)) static void init(void) {
  resolve();
  const char* s = getenv("EXO_ALLOC_SKIP_S");
  if (s) skip_s = atof(s);
  const char* w = getenv("EXO_ALLOC_WINDOW_S");
  if (w) window_s = atof(w);
  start_s = now_s();
}

__attribute__((destructor)) static void report(void) {
  double t = now_s() - start_s - skip_s;
  if (t > window_s) t = window_s;
  busy = 1;
  fprintf(stderr, "alloc_counter pid %d: allocations per thread over the last %.1f s:\n", getpid(), t);
  for (int i = 0; i < nthreads && i < MAX_THREADS; ++i)
    fprintf(stderr, "  %-16s tid %-7d %8lu  (%.1f/s)\n", threads[i].name, threads[i].tid,
            (unsigned long)threads[i].count, t > 0 ? (double)threads[i].count / t : 0.0);
}

void* malloc(size_t n) {
  resolve();
  if (!real_malloc) return bootstrap_alloc(n);
  count();
  return real_malloc(n);
}
void* calloc(size_t a, size_t b) {
  resolve();
  if (!real_calloc) return bootstrap_alloc(a * b); /* static buffer: already zero */
  count();
  return real_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  resolve();
  count();
  return real_realloc(p, n);
}
void free(void* p) {
  static void (*real_free)(void*);
  if ((char*)p >= bootstrap && (char*)p < bootstrap + sizeof bootstrap) return;
  if (!real_free) real_free = dlsym(RTLD_NEXT, "free");
  real_free(p);
}

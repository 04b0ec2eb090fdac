#include "exo/gateway/serial_link.hpp"

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <ctime>

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

namespace exo::gateway {
namespace {

int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// A stalled partial frame is given up after this long without a byte (PROTOCOL.md: 200 us is
// plenty at 2 Mbaud; a poll slice is coarser).
constexpr int64_t kIdleDropNs = 2'000'000;

}  // namespace

unsigned baud_constant(int baud) noexcept {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 3000000: return B3000000;
    case 4000000: return B4000000;
    default: return 0;
  }
}

bool set_raw_mode(int fd, int baud, std::string& error) {
  const speed_t speed = baud_constant(baud);
  if (speed == 0) {
    error = "unsupported baud rate " + std::to_string(baud);
    return false;
  }
  termios t{};
  if (tcgetattr(fd, &t) != 0) {
    error = std::string("tcgetattr: ") + std::strerror(errno);
    return false;
  }
  cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  // VMIN 1 / VTIME 0 with O_NONBLOCK: read() returns what is there or EAGAIN, never blocks, and
  // 0 only at hang-up (with VMIN 0 a tty's read() returns 0 for "no data" too). poll() waits.
  t.c_cc[VMIN] = 1;
  t.c_cc[VTIME] = 0;
  if (cfsetispeed(&t, speed) != 0 || cfsetospeed(&t, speed) != 0) {
    error = std::string("cfsetspeed: ") + std::strerror(errno);
    return false;
  }
  if (tcsetattr(fd, TCSANOW, &t) != 0) {
    error = std::string("tcsetattr: ") + std::strerror(errno);
    return false;
  }
  tcflush(fd, TCIOFLUSH);  // nothing stale from before the open
  return true;
}

int open_serial(const std::string& path, int baud, std::string& error) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    error = "cannot open " + path + ": " + std::strerror(errno);
    return -1;
  }
  if (isatty(fd) && !set_raw_mode(fd, baud, error)) {
    error = path + ": " + error;
    ::close(fd);
    return -1;
  }
  return fd;
}

const char* to_string(LinkEvent e) noexcept {
  switch (e) {
    case LinkEvent::Sensor: return "sensor frame";
    case LinkEvent::Timeout: return "no sensor frame (timeout)";
    case LinkEvent::Closed: return "device closed";
    case LinkEvent::Error: return "device error";
  }
  return "?";
}

SerialLink::SerialLink(int fd, link::Scales scales) noexcept : fd_(fd), scales_(scales) {}

SerialLink::~SerialLink() {
  if (fd_ >= 0) ::close(fd_);
}

LinkEvent SerialLink::read_once(bool& new_sensor, bool& got_bytes) noexcept {
  uint8_t buf[512];
  const ssize_t n = ::read(fd_, buf, sizeof buf);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return LinkEvent::Timeout;
    last_errno_ = errno;
    return errno == EIO ? LinkEvent::Closed : LinkEvent::Error;
  }
  if (n == 0) {
    // EOF (the other end is gone) - or "no data" on a tty someone set to VMIN 0: ask poll().
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 0) > 0 && (p.revents & POLLHUP)) return LinkEvent::Closed;
    return LinkEvent::Timeout;
  }
  got_bytes = true;
  parser_.consume(buf, static_cast<size_t>(n), scratch_, [&](const link::Frame& f) noexcept {
    switch (f.type) {
      case link::FrameType::Sensor:
        ++counters_.sensor_frames;
        if (unread_sensor_) ++counters_.sensor_frames_skipped;
        sensor_ = f.sensor;
        sensor_seq_ = f.seq;
        have_sensor_ = unread_sensor_ = new_sensor = true;
        break;
      case link::FrameType::BoardStatus:
        ++counters_.board_status_frames;
        board_status_ = f.board_status;
        have_board_status_ = true;
        break;
      case link::FrameType::Command: ++counters_.unexpected_frames; break;
    }
  });
  return LinkEvent::Sensor;
}

LinkEvent SerialLink::wait_sensor(int64_t timeout_ns) noexcept {
  const int64_t deadline = now_ns() + timeout_ns;
  int64_t last_byte = now_ns();
  unread_sensor_ = false;
  for (;;) {
    bool new_sensor = false;
    // Drain what is there.
    for (;;) {
      bool got = false;
      const LinkEvent e = read_once(new_sensor, got);
      if (e == LinkEvent::Closed || e == LinkEvent::Error) return e;
      if (!got) break;
      last_byte = now_ns();
    }
    if (new_sensor) return LinkEvent::Sensor;
    const int64_t now = now_ns();
    if (parser_.buffered() > 0 && now - last_byte >= kIdleDropNs) {
      // A stalled partial frame: give it up and search the rest again.
      while (parser_.drop_partial()) {
        ++counters_.partial_drops;
        while (parser_.next(scratch_)) {
          if (scratch_.type == link::FrameType::BoardStatus) {
            board_status_ = scratch_.board_status;
            have_board_status_ = true;
          }
        }
      }
    }
    if (now >= deadline) return LinkEvent::Timeout;
    int64_t wait = deadline - now;
    if (parser_.buffered() > 0) wait = std::min(wait, kIdleDropNs);
    pollfd p{fd_, POLLIN, 0};
    timespec ts{static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    const int r = ppoll(&p, 1, &ts, nullptr);
    if (r < 0) {
      if (errno == EINTR) continue;
      last_errno_ = errno;
      return LinkEvent::Error;
    }
    // A pty whose master closed reports POLLHUP (with POLLERR): the device is gone, not broken.
    if (r > 0 && (p.revents & POLLHUP) && !(p.revents & POLLIN)) return LinkEvent::Closed;
    if (r > 0 && (p.revents & POLLNVAL)) {
      last_errno_ = EBADF;
      return LinkEvent::Error;
    }
    if (r > 0 && (p.revents & POLLERR) && !(p.revents & POLLIN)) {
      // Ask read() what the error is: EIO on a tty whose other end went away = closed.
      bool dummy_sensor = false, dummy_bytes = false;
      const LinkEvent e = read_once(dummy_sensor, dummy_bytes);
      if (e == LinkEvent::Closed || e == LinkEvent::Error) return e;
      if (dummy_sensor) return LinkEvent::Sensor;
      if (!dummy_bytes) {
        last_errno_ = EIO;
        return LinkEvent::Error;
      }
    }
    // POLLIN (possibly with POLLHUP: read the last bytes first; EOF / EIO follows).
  }
}

bool SerialLink::send_command(const link::CommandFrame& command) noexcept {
  uint8_t buf[link::kMaxFrameSize];
  const size_t n = link::encode_command(command, command_seq_ + 1, buf, sizeof buf);
  if (n == 0) {
    ++counters_.write_errors;
    return false;
  }
  ++command_seq_;
  const ssize_t w = ::write(fd_, buf, n);
  if (w != static_cast<ssize_t>(n)) {
    ++counters_.write_errors;  // a partial frame is resynchronised over by the board's parser
    return false;
  }
  ++counters_.commands_sent;
  return true;
}

}  // namespace exo::gateway

// libFuzzer target for exo::link::Parser (gateway/PROTOCOL.md). Also compiled by gcc into the
// unit test gateway_link_fuzz_corpus_test, which replays tests/fuzz/corpus/link_parser/.
//
// Input: byte 0 = control: bits 0-2 = k, the number of chunk-size bytes that follow (0 = the
// stream in one piece); bit 3 = give up partial frames after every chunk (an idle link); bit 4 =
// repair CRCs: before parsing, every place in the stream that holds a whole frame but for its CRC
// gets the right CRC (left to right), so that mutated headers and payloads still reach the
// decoder: without it the fuzzer seldom makes a new valid frame. Bytes 1..k: chunk sizes (byte +
// 1, used in turn). The rest: the byte stream fed to the parser.
//
// Invariants (any failure aborts):
//   * every counter is monotone; bytes_received == bytes_in_frames + bytes_discarded + buffered();
//     frames_ok == sum of frames_by_type == frames returned; sequence gaps <= frames - 1;
//   * every returned frame is exactly the stream's bytes just consumed, passes check_frame with a
//     CRC that matches, decodes to itself, re-encodes to the same bytes, and its payload survives
//     wire -> SI -> wire unchanged;
//   * after the stream, giving up partial frames empties the buffer;
//   * without the give-ups, the frames and the counters do not depend on how the stream was split.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "exo/gateway/link_protocol.hpp"

namespace {

using namespace exo::link;

[[noreturn]] void fail(const char* what, int line) {
  std::fprintf(stderr, "link_parser_fuzz.cpp:%d: invariant failed: %s\n", line, what);
  std::abort();
}

#define EXO_FUZZ_CHECK(cond)            \
  do {                                  \
    if (!(cond)) fail(#cond, __LINE__); \
  } while (false)

bool not_below(const ParserStats& now, const ParserStats& before) {
  bool ok = now.bytes_received >= before.bytes_received &&
            now.bytes_in_frames >= before.bytes_in_frames &&
            now.bytes_discarded >= before.bytes_discarded && now.frames_ok >= before.frames_ok &&
            now.crc_errors >= before.crc_errors && now.length_errors >= before.length_errors &&
            now.header_errors >= before.header_errors &&
            now.truncated_frames >= before.truncated_frames;
  for (size_t t = 0; t < kFrameTypeCount; ++t)
    ok = ok && now.frames_by_type[t] >= before.frames_by_type[t] &&
         now.sequence_gaps[t] >= before.sequence_gaps[t];
  return ok;
}

uint16_t le16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

void check_returned(const Frame& f) {
  const auto type = static_cast<uint8_t>(f.type);
  EXO_FUZZ_CHECK(payload_size(type) != 0);
  EXO_FUZZ_CHECK(f.wire_size == kHeaderSize + payload_size(type) + kCrcSize);
  size_t size = 0;
  EXO_FUZZ_CHECK(check_frame(f.wire.data(), f.wire_size, size) == FrameCheck::Ok);
  EXO_FUZZ_CHECK(size == f.wire_size);
  const size_t crc_at = f.wire_size - kCrcSize;
  EXO_FUZZ_CHECK(crc16_ccitt_false(f.wire.data() + 2, crc_at - 2) == le16(f.wire.data() + crc_at));
  EXO_FUZZ_CHECK(f.wire[0] == kSync0 && f.wire[1] == kSync1 && f.wire[2] == kProtocolVersion);
  EXO_FUZZ_CHECK(f.seq == le32(f.wire.data() + 6));

  uint8_t again[kMaxFrameSize] = {};
  EXO_FUZZ_CHECK(encode(f, again, sizeof again) == f.wire_size);
  EXO_FUZZ_CHECK(std::memcmp(again, f.wire.data(), f.wire_size) == 0);
  EXO_FUZZ_CHECK(encode(f, again, f.wire_size - 1) == 0);  // one byte short: nothing written

  Frame decoded;
  EXO_FUZZ_CHECK(decode_frame(f.wire.data(), f.wire_size, decoded));
  EXO_FUZZ_CHECK(decoded.type == f.type && decoded.seq == f.seq);
  EXO_FUZZ_CHECK(decoded.sensor == f.sensor && decoded.command == f.command &&
                 decoded.board_status == f.board_status);

  switch (f.type) {
    case FrameType::Sensor: {
      const Scales scales;
      SensorFrame back;
      const ConvertResult r = sensor_to_wire(sensor_from_wire(f.sensor, scales), scales, back);
      EXO_FUZZ_CHECK(r.ok());
      EXO_FUZZ_CHECK(back == f.sensor);
      break;
    }
    case FrameType::Command: {
      CommandFrame back;
      const ConvertResult r = command_to_wire(command_from_wire(f.command), back);
      if (f.command.motor_mode == kMotorModeOff || f.command.motor_mode == kMotorModeTorque) {
        EXO_FUZZ_CHECK(r.ok());
        EXO_FUZZ_CHECK(back == f.command);
      } else {
        EXO_FUZZ_CHECK(r.status == ConvertStatus::InvalidMode);
      }
      break;
    }
    case FrameType::BoardStatus: break;
  }
}

// One pass over the stream with the given schedule; the frames' bytes are summed into a CRC so
// two passes can be compared.
struct Pass {
  Parser parser;
  Frame frame;
  ParserStats before;
  const uint8_t* stream = nullptr;
  uint64_t frames = 0;
  uint64_t frame_bytes = 0;
  uint16_t digest = 0xFFFF;

  void check_counters() {
    const ParserStats& s = parser.stats();
    EXO_FUZZ_CHECK(not_below(s, before));
    EXO_FUZZ_CHECK(s.bytes_received == s.bytes_in_frames + s.bytes_discarded + parser.buffered());
    EXO_FUZZ_CHECK(parser.buffered() <= Parser::kBufferSize);
    uint64_t by_type = 0;
    for (size_t t = 0; t < kFrameTypeCount; ++t) {
      by_type += s.frames_by_type[t];
      // The first frame of a type cannot be a gap.
      EXO_FUZZ_CHECK(s.frames_by_type[t] == 0 ? s.sequence_gaps[t] == 0
                                              : s.sequence_gaps[t] < s.frames_by_type[t]);
    }
    EXO_FUZZ_CHECK(by_type == s.frames_ok && s.frames_ok == frames);
    EXO_FUZZ_CHECK(s.bytes_in_frames == frame_bytes);
    before = s;
  }

  void drain() {
    while (parser.next(frame)) {
      ++frames;
      frame_bytes += frame.wire_size;
      check_counters();
      // The frame is exactly the bytes consumed last.
      const ParserStats& s = parser.stats();
      const uint64_t consumed = s.bytes_in_frames + s.bytes_discarded;
      EXO_FUZZ_CHECK(consumed >= frame.wire_size);
      EXO_FUZZ_CHECK(std::memcmp(stream + (consumed - frame.wire_size), frame.wire.data(),
                                 frame.wire_size) == 0);
      check_returned(frame);
      digest = crc16_ccitt_false(frame.wire.data(), frame.wire_size, digest);
    }
    check_counters();
  }

  void feed_chunk(const uint8_t* data, size_t n) {
    while (n > 0) {
      const size_t taken = parser.feed(data, n);
      EXO_FUZZ_CHECK(taken <= n);
      data += taken;
      n -= taken;
      check_counters();
      const uint64_t consumed = before.bytes_in_frames + before.bytes_discarded;
      drain();
      if (taken == 0) {  // the buffer was full: next() must have made room
        EXO_FUZZ_CHECK(parser.stats().bytes_in_frames + parser.stats().bytes_discarded > consumed);
      }
    }
  }

  void give_up_partials() {
    while (parser.drop_partial()) {
      check_counters();
      drain();
    }
    check_counters();
  }
};

// Gives every complete frame candidate in s[0, n) a matching CRC.
void repair_crcs(uint8_t* s, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    size_t size = 0;
    if (check_frame(s + i, n - i, size) != FrameCheck::BadCrc) continue;
    const uint16_t crc = crc16_ccitt_false(s + i + 2, size - kCrcSize - 2);
    s[i + size - 2] = static_cast<uint8_t>(crc & 0xFFu);
    s[i + size - 1] = static_cast<uint8_t>(crc >> 8);
  }
}

uint8_t g_repaired[1 << 16];

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const size_t k = data[0] & 7u;
  const bool drop_each_chunk = (data[0] & 8u) != 0;
  const bool repair = (data[0] & 16u) != 0;
  if (size < 1 + k) return 0;
  const uint8_t* sizes = data + 1;
  const uint8_t* stream = data + 1 + k;
  const size_t n = size - 1 - k;
  if (repair && n <= sizeof g_repaired) {
    std::memcpy(g_repaired, stream, n);
    repair_crcs(g_repaired, n);
    stream = g_repaired;
  }

  static Pass chunked;  // static: two parsers and frames stay off libFuzzer's small stack
  static Pass whole;
  chunked = Pass{};
  chunked.stream = stream;
  size_t at = 0;
  for (size_t i = 0; at < n; ++i) {
    const size_t chunk = k == 0 ? n : static_cast<size_t>(sizes[i % k]) + 1;
    const size_t len = chunk < n - at ? chunk : n - at;
    chunked.feed_chunk(stream + at, len);
    at += len;
    if (drop_each_chunk) chunked.give_up_partials();
  }
  EXO_FUZZ_CHECK(chunked.parser.stats().bytes_received == n);
  chunked.give_up_partials();
  EXO_FUZZ_CHECK(chunked.parser.buffered() == 0);
  EXO_FUZZ_CHECK(chunked.parser.stats().bytes_in_frames + chunked.parser.stats().bytes_discarded ==
                 n);

  if (!drop_each_chunk) {  // the split must not matter
    whole = Pass{};
    whole.stream = stream;
    whole.feed_chunk(stream, n);
    whole.give_up_partials();
    const ParserStats& a = chunked.parser.stats();
    const ParserStats& b = whole.parser.stats();
    EXO_FUZZ_CHECK(chunked.frames == whole.frames && chunked.digest == whole.digest);
    EXO_FUZZ_CHECK(a.bytes_discarded == b.bytes_discarded && a.crc_errors == b.crc_errors &&
                   a.length_errors == b.length_errors && a.header_errors == b.header_errors &&
                   a.truncated_frames == b.truncated_frames &&
                   a.frames_by_type == b.frames_by_type && a.sequence_gaps == b.sequence_gaps);
  }
  return 0;
}

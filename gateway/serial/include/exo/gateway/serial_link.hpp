// exo::gateway::SerialLink — the host end of the board link (gateway/PROTOCOL.md) over a file
// descriptor: a serial port in raw mode (or, in tests, a pty or a socket). It reads with poll()
// into the exo::link::Parser, keeps the newest sensor and board-status frames, writes command
// frames, and says why the link ended (closed, error, silence). No DDS; no allocation after
// construction.
#pragma once

#include <cstdint>
#include <string>

#include "exo/gateway/link_protocol.hpp"

namespace exo::gateway {

// Opens `path` read-write, non-blocking, without becoming its controlling terminal, and puts it
// in raw mode (cfmakeraw, 8N1, no flow control, `baud`, VMIN 0 / VTIME 0) if it is a terminal.
// Returns the fd, or -1 with `error` in words.
int open_serial(const std::string& path, int baud, std::string& error);
// Raw mode on an open terminal fd; false with `error` (also for an unsupported baud rate).
bool set_raw_mode(int fd, int baud, std::string& error);
// The termios speed constant of a baud rate, or 0 if there is none.
unsigned baud_constant(int baud) noexcept;

enum class LinkEvent : uint8_t {
  Sensor = 0,   // at least one new sensor frame was parsed
  Timeout = 1,  // none within the timeout
  Closed = 2,   // the other end closed the device (POLLHUP, EOF, EIO)
  Error = 3,    // a read or poll error (errno in last_errno())
};
const char* to_string(LinkEvent e) noexcept;

struct LinkCounters {
  uint64_t sensor_frames = 0;          // good sensor frames
  uint64_t sensor_frames_skipped = 0;  // good sensor frames replaced by a newer one before use
  uint64_t board_status_frames = 0;
  uint64_t unexpected_frames = 0;      // good frames of a type the host does not receive
  uint64_t partial_drops = 0;          // stalled partial frames given up after an idle gap
  uint64_t commands_sent = 0;
  uint64_t write_errors = 0;           // short or failed writes (the frame is lost)
};

class SerialLink {
 public:
  // Takes ownership of fd (closed by the destructor).
  explicit SerialLink(int fd, link::Scales scales = {}) noexcept;
  ~SerialLink();
  SerialLink(const SerialLink&) = delete;
  SerialLink& operator=(const SerialLink&) = delete;

  // Reads whatever is available; blocks (poll) until at least one new sensor frame was parsed,
  // the timeout passed, or the link closed or failed. Drains everything available, so a backlog
  // leaves only the newest sensor frame (the others are counted as skipped).
  LinkEvent wait_sensor(int64_t timeout_ns) noexcept;
  // Sends one command frame with the next host sequence number (from 1). False on a failed or
  // short write.
  bool send_command(const link::CommandFrame& command) noexcept;

  bool have_sensor() const noexcept { return have_sensor_; }
  uint32_t sensor_seq() const noexcept { return sensor_seq_; }
  const link::SensorFrame& sensor() const noexcept { return sensor_; }
  link::SensorSample sensor_si() const noexcept { return link::sensor_from_wire(sensor_, scales_); }
  bool have_board_status() const noexcept { return have_board_status_; }
  const link::BoardStatusFrame& board_status() const noexcept { return board_status_; }
  const link::ParserStats& parser_stats() const noexcept { return parser_.stats(); }
  const LinkCounters& counters() const noexcept { return counters_; }
  int last_errno() const noexcept { return last_errno_; }
  int fd() const noexcept { return fd_; }

 private:
  // One non-blocking read into the parser; Sensor if a new sensor frame came, Timeout if
  // nothing was there (EAGAIN), Closed/Error otherwise. `got_bytes` says whether bytes came.
  LinkEvent read_once(bool& new_sensor, bool& got_bytes) noexcept;

  int fd_ = -1;
  link::Scales scales_;
  link::Parser parser_;
  link::Frame scratch_{};
  bool have_sensor_ = false;
  bool unread_sensor_ = false;
  uint32_t sensor_seq_ = 0;
  link::SensorFrame sensor_{};
  bool have_board_status_ = false;
  link::BoardStatusFrame board_status_{};
  uint32_t command_seq_ = 0;
  LinkCounters counters_{};
  int last_errno_ = 0;
};

}  // namespace exo::gateway

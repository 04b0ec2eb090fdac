// exo::gateway::SerialLink over a real pty pair in-process: raw mode, frames through the
// termios layer, resynchronisation after garbage, CRC errors counted, closed device detected.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include <fcntl.h>
#include <sys/socket.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include "exo/gateway/serial_link.hpp"

using namespace exo::gateway;
using namespace exo::link;

namespace {

struct PtyPair {
  int master = -1;
  int slave = -1;
  std::string name;
  PtyPair() {
    char n[128] = {};
    EXPECT_EQ(openpty(&master, &slave, n, nullptr, nullptr), 0);
    name = n;
  }
  ~PtyPair() {
    if (master >= 0) close(master);
    if (slave >= 0) close(slave);
  }
};

std::vector<uint8_t> sensor_bytes(uint32_t seq, int32_t knee = 50000) {
  SensorFrame f{};
  f.knee_angle_10urad = knee;
  f.board_time_us = seq * 1000;
  f.emg_uv = {120, -340, 56, -7};
  std::vector<uint8_t> b(kMaxFrameSize);
  b.resize(encode_sensor(f, seq, b.data(), b.size()));
  return b;
}

void put(int fd, const std::vector<uint8_t>& b) {
  ASSERT_EQ(write(fd, b.data(), b.size()), static_cast<ssize_t>(b.size()));
}

}  // namespace

TEST(SerialLink, BaudConstants) {
  EXPECT_EQ(baud_constant(2000000), static_cast<unsigned>(B2000000));
  EXPECT_EQ(baud_constant(921600), static_cast<unsigned>(B921600));
  EXPECT_EQ(baud_constant(12345), 0u);
}

TEST(SerialLink, OpensPtyInRawModeAndReadsAFrame) {
  PtyPair p;
  std::string err;
  const int fd = open_serial(p.name, 2000000, err);
  ASSERT_GE(fd, 0) << err;
  termios t{};
  ASSERT_EQ(tcgetattr(fd, &t), 0);
  EXPECT_EQ(t.c_lflag & (ICANON | ECHO), 0u);
  EXPECT_EQ(cfgetospeed(&t), static_cast<speed_t>(B2000000));
  SerialLink link(fd);
  // Bytes that a cooked tty would translate (CR, 0x03 = ^C, 0x11 = XON) must pass unchanged.
  auto b = sensor_bytes(7, 0x0D11030D);
  put(p.master, b);
  ASSERT_EQ(link.wait_sensor(500'000'000), LinkEvent::Sensor);
  EXPECT_EQ(link.sensor_seq(), 7u);
  EXPECT_EQ(link.sensor().knee_angle_10urad, 0x0D11030D);
  EXPECT_NEAR(link.sensor_si().emg_mv[1], -0.340, 1e-12);
}

TEST(SerialLink, TimesOutWithoutFrames) {
  PtyPair p;
  std::string err;
  const int fd = open_serial(p.name, 2000000, err);
  ASSERT_GE(fd, 0) << err;
  SerialLink link(fd);
  EXPECT_EQ(link.wait_sensor(20'000'000), LinkEvent::Timeout);
}

TEST(SerialLink, ResynchronisesAfterGarbageAndCountsCrcErrors) {
  PtyPair p;
  std::string err;
  const int fd = open_serial(p.name, 2000000, err);
  ASSERT_GE(fd, 0) << err;
  SerialLink link(fd);
  put(p.master, {0x00, 0xA5, 0x13, 0xFF, 0xA5, 0x5A, 0x01});  // garbage with a false sync
  auto bad = sensor_bytes(1);
  bad[20] ^= 0x40;  // CRC error
  put(p.master, bad);
  put(p.master, sensor_bytes(2));
  ASSERT_EQ(link.wait_sensor(500'000'000), LinkEvent::Sensor);
  EXPECT_EQ(link.sensor_seq(), 2u);
  const ParserStats& s = link.parser_stats();
  EXPECT_GE(s.crc_errors + s.header_errors + s.length_errors, 1u);
  EXPECT_GE(s.crc_errors, 1u);
  EXPECT_GE(s.bytes_discarded, 7u + bad.size());
  EXPECT_EQ(s.frames_ok, 1u);
}

TEST(SerialLink, DropsAStalledPartialFrameAfterIdle) {
  PtyPair p;
  std::string err;
  const int fd = open_serial(p.name, 2000000, err);
  ASSERT_GE(fd, 0) << err;
  SerialLink link(fd);
  auto half = sensor_bytes(1);
  half.resize(30);
  put(p.master, half);
  EXPECT_EQ(link.wait_sensor(30'000'000), LinkEvent::Timeout);
  EXPECT_GE(link.counters().partial_drops, 1u);
  put(p.master, sensor_bytes(2));
  ASSERT_EQ(link.wait_sensor(500'000'000), LinkEvent::Sensor);
  EXPECT_EQ(link.sensor_seq(), 2u);
}

TEST(SerialLink, BacklogKeepsTheNewestSensorFrame) {
  PtyPair p;
  std::string err;
  const int fd = open_serial(p.name, 2000000, err);
  ASSERT_GE(fd, 0) << err;
  SerialLink link(fd);
  for (uint32_t s = 10; s < 15; ++s) put(p.master, sensor_bytes(s));
  usleep(20000);
  ASSERT_EQ(link.wait_sensor(500'000'000), LinkEvent::Sensor);
  EXPECT_EQ(link.sensor_seq(), 14u);
  EXPECT_EQ(link.counters().sensor_frames_skipped, 4u);
}

TEST(SerialLink, SendsCommandFramesTheBoardParses) {
  PtyPair p;
  std::string err;
  const int fd = open_serial(p.name, 2000000, err);
  ASSERT_GE(fd, 0) << err;
  SerialLink link(fd);
  CommandFrame c{};
  c.answers_sensor_seq = 1000;
  c.motor_mode = kMotorModeTorque;
  c.torque_ref_mnm = -12500;
  ASSERT_TRUE(link.send_command(c));
  ASSERT_TRUE(link.send_command(c));
  usleep(10000);
  uint8_t buf[256];
  const ssize_t n = read(p.master, buf, sizeof buf);
  ASSERT_EQ(n, static_cast<ssize_t>(2 * kCommandFrameSize));
  Parser parser;
  Frame f{};
  std::vector<uint32_t> seqs;
  parser.consume(buf, static_cast<size_t>(n), f, [&](const Frame& fr) {
    EXPECT_EQ(fr.type, FrameType::Command);
    EXPECT_EQ(fr.command, c);
    seqs.push_back(fr.seq);
  });
  EXPECT_EQ(seqs, (std::vector<uint32_t>{1, 2}));  // host commands number from 1
}

TEST(SerialLink, DetectsTheBoardClosingTheDevice) {
  PtyPair p;
  std::string err;
  const int fd = open_serial(p.name, 2000000, err);
  ASSERT_GE(fd, 0) << err;
  SerialLink link(fd);
  close(p.slave);
  p.slave = -1;
  put(p.master, sensor_bytes(1));
  ASSERT_EQ(link.wait_sensor(500'000'000), LinkEvent::Sensor);
  close(p.master);
  p.master = -1;
  EXPECT_EQ(link.wait_sensor(500'000'000), LinkEvent::Closed);
}

TEST(SerialLink, DetectsASocketPeerClosing) {
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  fcntl(sv[0], F_SETFL, O_NONBLOCK);
  SerialLink link(sv[0]);
  close(sv[1]);
  EXPECT_EQ(link.wait_sensor(500'000'000), LinkEvent::Closed);
}

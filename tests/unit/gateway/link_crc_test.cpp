// CRC-16/CCITT-FALSE (PROTOCOL.md, "CRC"): the catalogue's check value, continuation, and the
// table-driven implementation against the bit-by-bit definition.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "exo/gateway/link_protocol.hpp"

namespace exo::link {
namespace {

// The definition: polynomial 0x1021, MSB first, init 0xFFFF, no reflection, no final XOR.
uint16_t crc_bitwise(const uint8_t* data, size_t n) {
  unsigned crc = 0xFFFF;
  for (size_t i = 0; i < n; ++i) {
    crc ^= static_cast<unsigned>(data[i]) << 8;
    for (int b = 0; b < 8; ++b) crc = ((crc & 0x8000u) ? (crc << 1) ^ 0x1021u : crc << 1) & 0xFFFFu;
  }
  return static_cast<uint16_t>(crc);
}

TEST(LinkCrc, CheckValueOf123456789) {
  const char* check = "123456789";
  EXPECT_EQ(crc16_ccitt_false(reinterpret_cast<const uint8_t*>(check), std::strlen(check)), 0x29B1);
}

TEST(LinkCrc, EmptyInputIsTheInitialValue) {
  const uint8_t none[1] = {0};
  EXPECT_EQ(crc16_ccitt_false(none, 0), 0xFFFF);
  EXPECT_EQ(crc16_ccitt_false(nullptr, 5), 0xFFFF);
}

TEST(LinkCrc, KnownShortVectors) {
  const uint8_t a[] = {'A'};
  EXPECT_EQ(crc16_ccitt_false(a, 1), 0xB915);
  const uint8_t zeros[2] = {0, 0};
  EXPECT_EQ(crc16_ccitt_false(zeros, 2), crc_bitwise(zeros, 2));
}

TEST(LinkCrc, ContinuesOverSplitInput) {
  const char* check = "123456789";
  const auto* p = reinterpret_cast<const uint8_t*>(check);
  for (size_t split = 0; split <= 9; ++split)
    EXPECT_EQ(crc16_ccitt_false(p + split, 9 - split, crc16_ccitt_false(p, split)), 0x29B1);
}

TEST(LinkCrc, TableMatchesBitwiseDefinition) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 100);
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> data(static_cast<size_t>(len(rng)));
    for (auto& b : data) b = static_cast<uint8_t>(byte(rng));
    ASSERT_EQ(crc16_ccitt_false(data.data(), data.size()), crc_bitwise(data.data(), data.size()));
  }
}

TEST(LinkCrc, DetectsEverySingleByteError) {
  // Any error burst up to 16 bits changes a CRC-16: every corrupted byte of a frame is caught.
  uint8_t data[kMaxFrameSize] = {};
  for (size_t i = 0; i < sizeof data; ++i) data[i] = static_cast<uint8_t>(i * 37 + 11);
  const uint16_t good = crc16_ccitt_false(data, sizeof data);
  for (size_t i = 0; i < sizeof data; ++i)
    for (unsigned flip = 1; flip < 256; ++flip) {
      data[i] = static_cast<uint8_t>(data[i] ^ flip);
      ASSERT_NE(crc16_ccitt_false(data, sizeof data), good) << "byte " << i << " xor " << flip;
      data[i] = static_cast<uint8_t>(data[i] ^ flip);
    }
}

}  // namespace
}  // namespace exo::link

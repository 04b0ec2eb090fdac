#!/usr/bin/python3
"""Writes the seed corpus of link_parser_fuzz (tests/fuzz/corpus/link_parser/).

An implementation of gateway/PROTOCOL.md independent of the C++ one (struct + its own CRC), so
the seeds double as a cross-check of the byte layout: tests/unit/gateway/link_codec_test.cpp
compares its encoder with the example frames printed by `make_corpus.py --print-examples`.

Every seed starts with the fuzz target's control byte (and chunk sizes), see link_parser_fuzz.cpp.

    /usr/bin/python3 tests/fuzz/make_corpus.py            # (re)write the corpus
    /usr/bin/python3 tests/fuzz/make_corpus.py --print-examples
"""
import os
import struct
import sys

SYNC = b"\xa5\x5a"
VERSION = 1
SENSOR, COMMAND, BOARD_STATUS = 1, 2, 3


def crc16_ccitt_false(data, crc=0xFFFF):
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def frame(frame_type, seq, payload):
    body = struct.pack("<BBHI", VERSION, frame_type, len(payload), seq) + payload
    return SYNC + body + struct.pack("<H", crc16_ccitt_false(body))


def sensor(seq, board_time_us=1_000_000, knee=50_000, gear=120_000, motor=25_146,
           motor_vel=-10_000, spring=300, m2=-4_000, plate_um=12_345, emg=(120, -340, 56, -7),
           status=0x0004, last_cmd=999, latency_us=412):
    payload = struct.pack("<IiiiiiiihhhhHIH", board_time_us, knee, gear, motor, motor_vel, spring,
                          m2, plate_um, *emg, status, last_cmd, latency_us)
    assert len(payload) == 48
    return frame(SENSOR, seq, payload)


def command(seq, answers=1000, mode=1, torque_mnm=-12_500, setpoint_um=15_000, flags=0x0001):
    payload = struct.pack("<IBiiH", answers, mode, torque_mnm, setpoint_um, flags)
    assert len(payload) == 15
    return frame(COMMAND, seq, payload)


def board_status(seq, uptime_ms=3_600_000, board_time_us=1_000_000, fw=0x0102,
                 watchdog_us=5_000, rx_ok=123_456, rx_crc=3, rx_framing=1, rx_discarded=77,
                 status=0x0000):
    payload = struct.pack("<IIHHIIIIH", uptime_ms, board_time_us, fw, watchdog_us, rx_ok, rx_crc,
                          rx_framing, rx_discarded, status)
    assert len(payload) == 30
    return frame(BOARD_STATUS, seq, payload)


def whole(stream):  # control byte 0: the stream in one piece
    return b"\x00" + stream


def chunks(sizes, stream, give_up_each_chunk=False):
    control = len(sizes) | (8 if give_up_each_chunk else 0)
    return bytes([control] + [s - 1 for s in sizes]) + stream


def seeds():
    s1000 = sensor(1000)
    c7 = command(7)
    bad_crc = bytearray(sensor(1001))
    bad_crc[-1] ^= 0x40
    garbage = bytes([0x00, 0x11, 0xA5, 0x00, 0x5A, 0xFF, 0x42])  # a lone A5, no sync pair
    false_sync = SYNC + bytes([VERSION, SENSOR, 48, 0]) + b"\x01\x02\x03\x04"
    too_long = SYNC + bytes([VERSION, SENSOR, 0xFF, 0x00]) + b"\x00" * 4
    return {
        "sensor_valid.bin": whole(s1000),
        "command_valid.bin": whole(c7),
        "board_status_valid.bin": whole(board_status(1)),
        "three_types_bytewise.bin": chunks([1], s1000 + c7 + board_status(2)),
        "sensor_bad_crc.bin": whole(bytes(bad_crc) + sensor(1002)),
        "garbage_then_sensor.bin": chunks([3, 17], garbage + s1000 + garbage + sensor(1001)),
        "false_sync_then_command.bin": whole(false_sync + c7 + command(8)),
        "length_above_max.bin": whole(too_long + s1000),
        "truncated_then_sensor.bin": chunks([20, 60], s1000[:20] + sensor(1001)),
        "sequence_gap.bin": whole(sensor(5) + sensor(7) + command(1) + command(1)),
        "truncated_idle.bin": chunks([10, 27], s1000[:10] + c7, give_up_each_chunk=True),
        # Longer than the parser's 256-byte buffer: a full buffer, and a partial frame moved to
        # its front.
        "long_stream_whole.bin": whole(long_stream()),
        "long_stream_chunks.bin": chunks([200, 256, 37], long_stream()),
        # Control bit 4: the fuzz target repairs the CRCs (here all zeroed) before parsing.
        "repair_crcs.bin": bytes([0x10]) + zero_crcs(long_stream()),
        "repair_crcs_bytewise.bin": bytes([0x11, 0x00]) + zero_crcs(sensor(1) + command(1)),
    }


def zero_crcs(stream):
    """The stream with the CRC of every frame in it set to 0 (frames found by their sync pair)."""
    out = bytearray(stream)
    i = 0
    while i + 6 <= len(out):
        if out[i:i + 2] == SYNC and out[i + 2] == VERSION:
            end = i + 10 + struct.unpack_from("<H", out, i + 4)[0] + 2
            if end <= len(out):
                out[end - 2:end] = b"\x00\x00"
                i = end
                continue
        i += 1
    return bytes(out)


def long_stream():
    stream = b""
    for i in range(12):
        stream += sensor(2000 + i) + bytes([0x13, 0xA5, 0x37][: i % 4]) + command(100 + i)
        if i % 3 == 0:
            stream += board_status(10 + i)
    return stream


def main():
    if "--print-examples" in sys.argv:
        for name, data in (("sensor seq 1000", sensor(1000)), ("command seq 7", command(7)),
                           ("board status seq 1", board_status(1))):
            print(name + ":", " ".join(f"{b:02X}" for b in data))
        return
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "link_parser")
    os.makedirs(out, exist_ok=True)
    for name, data in seeds().items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(data)
    print(f"{len(seeds())} seeds in {out}")


if __name__ == "__main__":
    main()

"""The one Python implementation of the bus's end-to-end protection (the C one
is firmware/protocol/e2e.c): a CRC-8 SAE J1850 (poly 0x1D, init 0xFF, no
reflection, xorout 0xFF; check value 0x4B over "123456789") over the 16-bit
data id (the CAN id, little-endian) and bytes 0..6, in byte 7, and a 4-bit
alive counter in byte 6 bits 4..7. The tests check it and the C code against
crccheck's Crc8SaeJ1850, an independent implementation."""
from __future__ import annotations

ALIVE_BYTE = 6   # E2E_ALIVE_BYTE of e2e.h
CRC_BYTE = 7     # E2E_CRC_BYTE of e2e.h

_POLY = 0x1D


def _table() -> bytes:
    out = bytearray(256)
    for i in range(256):
        crc = i
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        out[i] = crc
    return bytes(out)


_TABLE = _table()


def crc8_j1850(data: bytes, crc_in: int = 0x00) -> int:
    """e2e_crc8_j1850 of e2e.c: crc_in is a previous result (chaining) or 0x00
    to start, so crc8_j1850(b + c) == crc8_j1850(c, crc8_j1850(b))."""
    crc = (crc_in ^ 0xFF) & 0xFF
    for byte in data:
        crc = _TABLE[crc ^ byte]
    return crc ^ 0xFF


def e2e_crc(frame: bytes | bytearray, data_id: int) -> int:
    """The CRC e2e_protect writes into byte 7: over the data id (LE) and bytes 0..6."""
    return crc8_j1850(bytes(frame[:CRC_BYTE]), crc8_j1850(bytes([data_id & 0xFF, data_id >> 8])))


def e2e_valid(frame: bytes, data_id: int) -> bool:
    """True if an 8-byte frame passes e2e_check's CRC test (the counter is not checked)."""
    return len(frame) == 8 and frame[CRC_BYTE] == e2e_crc(frame, data_id)


def e2e_protect(frame: bytes, data_id: int, counter: int) -> bytes:
    """e2e_protect of e2e.c: counter into byte 6 bits 4..7, CRC into byte 7."""
    f = bytearray(frame)
    f[ALIVE_BYTE] = (f[ALIVE_BYTE] & 0x0F) | ((counter & 0x0F) << 4)
    f[CRC_BYTE] = e2e_crc(f, data_id)
    return bytes(f)

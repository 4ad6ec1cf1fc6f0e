"""rtps_fuzz.py: capture real RTPS datagrams on loopback and mutate them (used by test_fuzz_rtps.py).

Capture: an AF_PACKET socket on `lo` (needs CAP_NET_RAW) sees every datagram of a live session between the
node and rclpy: SPDP/SEDP, DATA and DATA_FRAG, HEARTBEAT, ACKNACK, GAP, service requests. Without the
capability, a UDP socket on a same-host SPDP port that no participant uses (RustDDS announces itself to
127.0.0.1 on the well-known ports of participant ids 0..11) still catches real SPDP datagrams.

Mutations know the RTPS layout (RTPS 2.5, section 9.4): submessage lengths, DATA_FRAG fragment numbers,
fragment and sample sizes, sequence numbers of HEARTBEAT/ACKNACK/GAP/NACK_FRAG, bitmap sizes, a DATA turned
into a DATA_FRAG of the same writer (so it reaches the node's fragment assembler), plus truncation, byte
flips, splices and repeats. Everything is drawn from a seeded random.Random: a run is reproducible.
"""

from __future__ import annotations

import os
import random
import select
import socket
import struct
import time

PB, DG, PG = 7400, 250, 2
RTPS_HEADER = 20

PAD, ACKNACK, HEARTBEAT, GAP, INFO_TS, INFO_SRC, INFO_DST = 0x01, 0x06, 0x07, 0x08, 0x09, 0x0C, 0x0E
NACK_FRAG, HEARTBEAT_FRAG, DATA, DATA_FRAG = 0x12, 0x13, 0x15, 0x16
NAMES = {PAD: "PAD", ACKNACK: "ACKNACK", HEARTBEAT: "HEARTBEAT", GAP: "GAP", INFO_TS: "INFO_TS",
         INFO_SRC: "INFO_SRC", INFO_DST: "INFO_DST", NACK_FRAG: "NACK_FRAG", HEARTBEAT_FRAG: "HEARTBEAT_FRAG",
         DATA: "DATA", DATA_FRAG: "DATA_FRAG"}


def spdp_unicast_port(dom: int, pid: int) -> int:
    return PB + DG * dom + 10 + PG * pid


def domain_ports(dom: int) -> range:
    return range(PB + DG * dom, PB + DG * (dom + 1))


# ------------------------------------------------------------------ sockets of a process
def udp_sockets(pid: int) -> list[tuple[str, int]]:
    """(local address, port) of every UDP socket process `pid` holds, from /proc/PID/fd and /proc/net/udp{,6}."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(int(link[8:-1]))
    out = []
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if int(f[9]) not in inodes:
                continue
            ip_hex, port_hex = f[1].split(":")
            if len(ip_hex) == 8:
                ip = socket.inet_ntoa(struct.pack("<I", int(ip_hex, 16)))
            else:
                raw = bytes.fromhex(ip_hex)
                ip = socket.inet_ntop(socket.AF_INET6, b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4)))
            out.append((ip, int(port_hex, 16)))
    return out


# ------------------------------------------------------------------ capture
def capture(dom: int, extra_ports: set[int], seconds: float, limit: int = 4000) -> tuple[list[bytes], str]:
    """RTPS datagrams sent on loopback to the domain's ports (or extra_ports) for `seconds`, and how."""
    wanted = set(domain_ports(dom)) | extra_ports
    try:
        s = socket.socket(socket.AF_PACKET, socket.SOCK_DGRAM, socket.htons(0x0800))
        s.bind(("lo", 0))
        how = "AF_PACKET on lo"
    except (PermissionError, OSError):
        s = None
    got: list[bytes] = []
    deadline = time.monotonic() + seconds
    if s is not None:
        s.setblocking(False)
        while time.monotonic() < deadline and len(got) < limit:
            if not select.select([s], [], [], 0.1)[0]:
                continue
            pkt, addr = s.recvfrom(70000)
            if addr[2] == socket.PACKET_OUTGOING or len(pkt) < 28 or pkt[9] != 17:
                continue
            ihl = (pkt[0] & 0x0F) * 4
            _sport, dport, ulen = struct.unpack_from("!HHH", pkt, ihl)
            payload = pkt[ihl + 8: ihl + ulen]
            if dport in wanted and payload[:4] == b"RTPS":
                got.append(bytes(payload))
        s.close()
        return got, how
    # No CAP_NET_RAW: the SPDP announcements to a free same-host participant slot.
    for pid in range(11, 0, -1):
        u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            u.bind(("127.0.0.1", spdp_unicast_port(dom, pid)))
            break
        except OSError:
            u.close()
    else:
        return [], "no capture socket"
    u.settimeout(0.2)
    while time.monotonic() < deadline and len(got) < limit:
        try:
            data = u.recv(70000)
        except socket.timeout:
            continue
        if data[:4] == b"RTPS":
            got.append(data)
    u.close()
    return got, f"SPDP port of participant {pid}"


# ------------------------------------------------------------------ RTPS structure
def submessages(d: bytes) -> list[tuple[int, int, int, int]]:
    """(offset, id, flags, body length) of each submessage, as far as the datagram parses."""
    out, i = [], RTPS_HEADER
    while i + 4 <= len(d):
        sid, flags = d[i], d[i + 1]
        n = struct.unpack_from("<H" if flags & 1 else ">H", d, i + 2)[0]
        if n == 0 and sid not in (PAD, INFO_TS):
            n = len(d) - i - 4
        if i + 4 + n > len(d):
            break
        out.append((i, sid, flags, n))
        i += 4 + n
    return out


def kinds(d: bytes) -> tuple:
    return tuple(sorted({NAMES.get(s[1], hex(s[1])) for s in submessages(d)}))


def select_corpus(datagrams: list[bytes], per_kind: int = 40, total: int = 400) -> list[bytes]:
    """Up to per_kind datagrams of each submessage mix (the rarest kept too), at most total."""
    by_kind: dict[tuple, list[bytes]] = {}
    for d in datagrams:
        by_kind.setdefault(kinds(d), []).append(d)
    corpus = []
    for k in sorted(by_kind, key=lambda k: len(by_kind[k])):
        corpus += by_kind[k][:per_kind]
    return corpus[:total]


def _put(b: bytearray, off: int, fmt: str, flags: int, value) -> None:
    if off + struct.calcsize(fmt) <= len(b):
        struct.pack_into(("<" if flags & 1 else ">") + fmt, b, off, value)


ABSURD_U32 = [0, 1, 2, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFE, 0xFFFFFFFF]
ABSURD_U16 = [0, 1, 3, 0x7FFF, 0xFFFC, 0xFFFF]
ABSURD_SN = [(0, 0), (-1, 0xFFFFFFFF), (0x7FFFFFFF, 0xFFFFFFFF), (-0x80000000, 0), (0, 0xFFFFFFFF), (1 << 20, 0)]


def _sn(b: bytearray, off: int, flags: int, rng: random.Random) -> None:
    hi, lo = rng.choice(ABSURD_SN)
    _put(b, off, "i", flags, hi)
    _put(b, off + 4, "I", flags, lo)


class Mutator:
    """Mutations of captured datagrams; each returns (name, bytes)."""

    def __init__(self, corpus: list[bytes], seed: int):
        self.corpus = corpus
        self.rng = random.Random(seed)
        self.ops = [self.truncate, self.flip, self.sub_length, self.datafrag_fields, self.data_to_frag,
                    self.sequence_numbers, self.bitmaps, self.payload_u16, self.splice, self.repeat,
                    self.spoof_prefix]
        only = [o for o in os.environ.get("CLOTH_SIM_FUZZ_OPS", "").split(",") if o]
        if only:  # to find which mutation a failure needs
            self.ops = [op for op in self.ops if op.__name__ in only]

    def next(self) -> tuple[str, bytes]:
        d = bytearray(self.rng.choice(self.corpus))
        op = self.rng.choice(self.ops)
        return op.__name__, bytes(op(d))[:65507]

    def _pick(self, d: bytes, ids: set[int] | None = None):
        subs = [s for s in submessages(d) if ids is None or s[1] in ids]
        return self.rng.choice(subs) if subs else None

    def truncate(self, d: bytearray) -> bytearray:
        return d[: self.rng.randrange(len(d))]

    def flip(self, d: bytearray) -> bytearray:
        for _ in range(self.rng.randint(1, 8)):
            i = self.rng.randrange(len(d))
            d[i] ^= self.rng.randint(1, 255)
        return d

    def sub_length(self, d: bytearray) -> bytearray:
        s = self._pick(d)
        if s:
            off, _sid, flags, n = s
            v = self.rng.choice(ABSURD_U16 + [n + 4, max(0, n - 4), n + 1])
            _put(d, off + 2, "H", flags, v & 0xFFFF)
        return d

    def datafrag_fields(self, d: bytearray) -> bytearray:
        s = self._pick(d, {DATA_FRAG})
        if not s:
            return self.data_to_frag(d)
        off, _sid, flags, _n = s
        body = off + 4
        for field in self.rng.sample(["start", "count", "size", "sample", "sn"], self.rng.randint(1, 3)):
            if field == "start":
                _put(d, body + 20, "I", flags, self.rng.choice(ABSURD_U32))
            elif field == "count":
                _put(d, body + 24, "H", flags, self.rng.choice(ABSURD_U16))
            elif field == "size":
                _put(d, body + 26, "H", flags, self.rng.choice(ABSURD_U16))
            elif field == "sample":
                _put(d, body + 28, "I", flags, self.rng.choice(ABSURD_U32 + [1 << 20, 1 << 28]))
            else:
                _sn(d, body + 12, flags, self.rng)
        return d

    def data_to_frag(self, d: bytearray) -> bytearray:
        """A DATA of a real writer re-sent as a DATA_FRAG with absurd fragment fields and a fresh sequence
        number, so the node's reader of that writer takes it to its fragment assembler."""
        s = self._pick(d, {DATA})
        if not s:
            return self.flip(d)
        off, _sid, flags, n = s
        body = bytes(d[off + 4: off + 4 + n])
        if len(body) < 20:
            return self.flip(d)
        otiq = struct.unpack_from("<H" if flags & 1 else ">H", body, 2)[0]
        rest = body[4 + otiq:] if 4 + otiq <= len(body) else b""
        e = "<" if flags & 1 else ">"
        frag_size = self.rng.choice([1, 8, 256, 1024, 0xFFFF, 0])
        sample = self.rng.choice([len(rest), 1 << 16, 1 << 24, 0x7FFFFFFF, 0xFFFFFFFF, 0])
        start = self.rng.choice([1, 1, 2, 0x7FFFFFFF, 0xFFFFFFFF, 0])
        count = self.rng.choice([1, 1, 2, 0xFFFF, 0])
        sn_low = self.rng.randrange(1 << 20, 1 << 31)
        new_body = (body[:12] + struct.pack(e + "iI", 0, sn_low)
                    + struct.pack(e + "IHHI", start, count, frag_size, sample) + rest)
        new_body = new_body[:2] + struct.pack(e + "H", 28) + new_body[4:]
        frag_flags = (flags & 0x03)  # E and Q keep their bits; D/K/N of DATA do not exist in DATA_FRAG
        sub = bytes([DATA_FRAG, frag_flags]) + struct.pack(e + "H", len(new_body) & 0xFFFF) + new_body
        return d[:off] + bytearray(sub) + d[off + 4 + n:]

    def sequence_numbers(self, d: bytearray) -> bytearray:
        s = self._pick(d, {HEARTBEAT, GAP, ACKNACK, NACK_FRAG, HEARTBEAT_FRAG, DATA})
        if not s:
            return self.sub_length(d)
        off, sid, flags, _n = s
        body = off + 4
        if sid == HEARTBEAT:  # readerId, writerId, firstSN, lastSN, count
            _sn(d, body + 8, flags, self.rng)
            _sn(d, body + 16, flags, self.rng)
        elif sid in (GAP, ACKNACK, NACK_FRAG, HEARTBEAT_FRAG, DATA):
            _sn(d, body + (12 if sid == DATA else 8), flags, self.rng)
        return d

    def bitmaps(self, d: bytearray) -> bytearray:
        """numBits of an ACKNACK / NACK_FRAG / GAP set: absurd (far beyond the 256 allowed, or the bitmap)."""
        s = self._pick(d, {ACKNACK, NACK_FRAG, GAP})
        if not s:
            return self.flip(d)
        off, sid, flags, _n = s
        body = off + 4
        num_bits_at = {ACKNACK: 16, NACK_FRAG: 24, GAP: 24}[sid]
        _put(d, body + num_bits_at, "I", flags, self.rng.choice([257, 0xFFFF, 0xFFFFFFFF, 0x80000000, 32]))
        if self.rng.random() < 0.5:
            _put(d, body + num_bits_at - 4, "I", flags, self.rng.choice(ABSURD_U32))
        return d

    def payload_u16(self, d: bytearray) -> bytearray:
        """An aligned u16 inside a submessage body (parameter ids and lengths, string lengths) set absurd."""
        s = self._pick(d, {DATA, DATA_FRAG})
        if not s:
            return self.flip(d)
        off, _sid, flags, n = s
        if n < 24:
            return d
        for _ in range(self.rng.randint(1, 4)):
            i = off + 4 + 20 + 2 * self.rng.randrange((n - 22) // 2)
            _put(d, i, "H", self.rng.randint(0, 1), self.rng.choice(ABSURD_U16))
        return d

    def splice(self, d: bytearray) -> bytearray:
        other = self.rng.choice(self.corpus)
        subs = submessages(other)
        if not subs:
            return self.truncate(d)
        a = self.rng.choice(subs)
        return d[:RTPS_HEADER] + bytearray(other[a[0]:]) + d[RTPS_HEADER:]

    def repeat(self, d: bytearray) -> bytearray:
        s = self._pick(d)
        if not s:
            return self.flip(d)
        off, _sid, _flags, n = s
        chunk = bytes(d[off: off + 4 + n])
        times = min(self.rng.choice([2, 16, 256, 4096]), 60000 // max(1, len(chunk)))
        return d[:RTPS_HEADER] + bytearray(chunk * times)

    def spoof_prefix(self, d: bytearray) -> bytearray:
        """Another (invented) participant sending the same submessages, then one more mutation."""
        d[8:20] = bytes(self.rng.randrange(256) for _ in range(12))
        op = self.rng.choice([self.flip, self.datafrag_fields, self.data_to_frag, self.sequence_numbers])
        return op(d)

"""Several MAVLink frames per UDP datagram (sitl_bridge/mavlink/links.py, `Link.batch`).

A lockstep tick's telemetry and its LS_TICK leave the bridge as one datagram on each link, in
order, LS_TICK last; the real readers take every frame of it: the companion's own link
(`companion.link.autopilot.AutopilotLink`, pymavlink underneath) and MAVSDK (its MavlinkDirect
plugin sees every message MAVSDK parsed). The datagrams are checked with a framer of this
file's own, not with the parsers under test.
"""

from __future__ import annotations

import asyncio
import itertools
import os
import select
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink.dialects.v20 import ardupilotmega as apm
from test_sitl_support import free_udp_port, start_lockstep_bridge, stop_bridge

from companion.clock import ManualClock
from companion.link.autopilot import AutopilotLink
from companion.params import defaults
from companion.runtime.params import LinkParams
from sitl_bridge.mavlink.links import DATAGRAM_MAX_BYTES, datagrams

MSG_NAMED_VALUE_INT = 252
MSG_HIGHRES_IMU = 105
MSG_SIM_STATE = 108
TICKS = 60


@dataclass(frozen=True)
class Frame:
    msgid: int
    seq: int
    sysid: int
    compid: int
    raw: bytes


def split_frames(datagram: bytes) -> list[Frame]:
    """MAVLink 2 frames back to back (the wire format: STX 0xFD, payload length, flags, seq,
    sysid, compid, 3-byte id, payload, CRC, and a 13-byte signature when flagged)."""
    out, i = [], 0
    while i < len(datagram):
        assert datagram[i] == 0xFD, f"byte {i} of a datagram is not a MAVLink 2 start"
        length, flags = datagram[i + 1], datagram[i + 2]
        total = 10 + length + 2 + (13 if flags & 0x01 else 0)
        raw = datagram[i : i + total]
        assert len(raw) == total, "a frame cut at the datagram's end"
        msgid = int.from_bytes(raw[7:10], "little")
        out.append(Frame(msgid, raw[4], raw[5], raw[6], raw))
        i += total
    return out


def is_ls_tick(msg: apm.MAVLink_message) -> bool:
    if msg.get_type() != "NAMED_VALUE_INT":
        return False
    name = msg.name if isinstance(msg.name, str) else msg.name.decode()
    return bool(name.rstrip("\x00") == "LS_TICK")


def ls_tick_of(frame: Frame) -> int | None:
    if frame.msgid != MSG_NAMED_VALUE_INT:
        return None
    msg = apm.MAVLink(None).parse_char(frame.raw)
    return int(msg.value) if is_ls_tick(msg) else None


# --- the pure part ---------------------------------------------------------------------------


def test_frames_are_joined_in_order_into_datagrams_no_larger_than_the_limit() -> None:
    frames = [bytes([i]) * n for i, n in enumerate([300, 500, 600, 100, 1472, 2000, 40, 40])]
    out = datagrams(frames, 1472)
    assert b"".join(out) == b"".join(frames)  # nothing lost, nothing reordered
    assert [len(d) for d in out] == [1400, 100, 1472, 2000, 80]
    assert datagrams([]) == []
    assert DATAGRAM_MAX_BYTES == 1500 - 20 - 8


# --- the bridge against the companion's link -------------------------------------------------


class Relay:
    """Between the bridge's companion link and a reader: keeps every datagram the bridge sent
    and passes it on unchanged; the reader's datagrams go back to the bridge."""

    def __init__(self, listen_port: int, reader_port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", listen_port))
        self.reader = ("127.0.0.1", reader_port)
        self.bridge: tuple[str, int] | None = None
        self.from_bridge: list[bytes] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            readable, _, _ = select.select([self.sock], [], [], 0.05)
            if not readable:
                continue
            data, addr = self.sock.recvfrom(65535)
            if addr == self.reader:
                if self.bridge is not None:
                    self.sock.sendto(data, self.bridge)
            else:
                self.bridge = addr
                self.from_bridge.append(data)
                self.sock.sendto(data, self.reader)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.sock.close()


@pytest.mark.sim
@pytest.mark.timeout(60)
def test_a_lockstep_tick_is_one_datagram_and_the_companion_link_reads_every_frame(
    tmp_path: Path,
) -> None:
    relay_port, link_port, gcs_port = free_udp_port(), free_udp_port(), free_udp_port()
    relay = Relay(relay_port, link_port)
    clock = ManualClock()
    link = AutopilotLink(f"udpin:127.0.0.1:{link_port}", defaults(LinkParams), clock, 5.0)
    log = tmp_path / "bridge.log"
    # No copies of LS_TICK inside this short run: one datagram per tick exactly.
    bridge = start_lockstep_bridge(log, gcs_port, relay_port, "--lockstep-retry", "5")
    read: list[tuple[int, int]] = []  # (msgid, seq) of every message the link handed over
    try:
        answered = 0
        deadline = time.monotonic() + 40
        while answered < TICKS and time.monotonic() < deadline:
            link.wait_readable(0.1)
            for msg in link.poll():
                if msg.get_srcComponent() != 1:
                    continue
                read.append((msg.get_msgId(), msg.get_seq()))
                if is_ls_tick(msg):
                    k = int(msg.value)
                    clock.set(msg.time_boot_ms / 1000.0)
                    link.mav.named_value_int_send(msg.time_boot_ms, b"LS_DONE", k)
                    answered = max(answered, k)
        assert answered >= TICKS, f"lockstep reached tick {answered} only"
        time.sleep(0.2)  # the relay's last datagrams
    finally:
        stop_bridge(bridge, log)
        link.close()
        relay.close()

    per_datagram = [split_frames(d) for d in relay.from_bridge]
    sent = [f for frames in per_datagram for f in frames]
    # Every frame the bridge sent, in order, reached the companion's link as a message.
    assert [(f.msgid, f.seq) for f in sent][: len(read)] == read
    assert len(read) >= len(sent) - 3 * 12  # only what came after the last poll is unread
    # Frames numbered without a gap: one sender, nothing dropped or duplicated in batching.
    seqs = [f.seq for f in sent]
    assert all((b - a) % 256 == 1 for a, b in itertools.pairwise(seqs))
    # Each stepped tick is one datagram: its telemetry, then its LS_TICK, last.
    ticks = [ls_tick_of(frames[-1]) for frames in per_datagram]
    stepped = [(k, frames) for k, frames in zip(ticks, per_datagram, strict=True) if k and k > 1]
    assert [k for k, _ in stepped][: TICKS - 1] == list(range(2, TICKS + 1))
    for k, frames in stepped[: TICKS - 1]:
        assert sum(ls_tick_of(f) is not None for f in frames) == 1, k
        ids = {f.msgid for f in frames}
        assert {MSG_HIGHRES_IMU, MSG_SIM_STATE} <= ids, (k, ids)  # the 50 Hz streams
        assert sum(len(f.raw) for f in frames) <= DATAGRAM_MAX_BYTES


# --- the bridge against MAVSDK ----------------------------------------------------------------


@pytest.mark.sim
@pytest.mark.timeout(90)
def test_mavsdk_reads_every_message_of_the_batched_ground_station_datagrams(
    tmp_path: Path,
) -> None:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync

    gcs_port, companion_port = free_udp_port(), free_udp_port()
    companion = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    companion.bind(("127.0.0.1", companion_port))
    companion.setblocking(False)
    log = tmp_path / "bridge.log"
    bridge = start_lockstep_bridge(log, gcs_port, companion_port)
    encoder = apm.MAVLink(None, srcSystem=1, srcComponent=191)

    def answer_ticks(bridge_addr: list[tuple[str, int]]) -> int:
        """Play the companion: LS_DONE for every LS_TICK waiting; the latest tick answered."""
        latest = 0
        parser = apm.MAVLink(None)
        while True:
            try:
                data, addr = companion.recvfrom(65535)
            except BlockingIOError:
                return latest
            bridge_addr[:] = [addr]
            for msg in parser.parse_buffer(data) or []:
                if is_ls_tick(msg):
                    frame = apm.MAVLink_named_value_int_message(
                        msg.time_boot_ms, b"LS_DONE", msg.value
                    ).pack(encoder)
                    companion.sendto(frame, addr)
                    latest = max(latest, int(msg.value))

    async def main() -> tuple[list[int], list[int], int]:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://0.0.0.0:{gcs_port}")
            system = await mavsdk.first_autopilot(timeout_s=10.0)
            assert system is not None, "MAVSDK found no autopilot"
            direct = MavlinkDirectAsync(system)
            highres_us: list[int] = []
            raw_us: list[int] = []

            async def collect(name: str, into: list[int], key: str) -> None:
                import json

                async for m in direct.subscribe_message(name):
                    into.append(int(json.loads(m.fields_json)[key]))

            tasks = [
                asyncio.create_task(collect("HIGHRES_IMU", highres_us, "time_usec")),
                asyncio.create_task(collect("RAW_IMU", raw_us, "time_usec")),
            ]
            await asyncio.sleep(0.5)  # the subscriptions in place before time starts
            bridge_addr: list[tuple[str, int]] = []
            latest = 0
            deadline = time.monotonic() + 40
            while latest < TICKS and time.monotonic() < deadline:
                latest = max(latest, answer_ticks(bridge_addr))
                await asyncio.sleep(0.002)
            await asyncio.sleep(0.5)  # MAVSDK's last callbacks
            for task in tasks:
                task.cancel()
            return highres_us, raw_us, latest

    try:
        highres_us, raw_us, latest = asyncio.run(main())
    finally:
        stop_bridge(bridge, log)
        companion.close()
    assert latest >= TICKS, f"lockstep reached tick {latest} only"
    # HIGHRES_IMU and RAW_IMU go with every tick, in the same datagram (so at most one of
    # them first in it): MAVSDK saw each of both, tick after tick.
    period_us = 20_000
    for name, stamps in (("HIGHRES_IMU", highres_us), ("RAW_IMU", raw_us)):
        ks = [round(t / period_us) for t in stamps]
        assert ks, f"MAVSDK saw no {name}"
        assert ks == list(range(ks[0], ks[-1] + 1)), f"MAVSDK missed a tick's {name}: {ks}"
        assert ks[-1] - ks[0] >= TICKS - 5, (name, ks)

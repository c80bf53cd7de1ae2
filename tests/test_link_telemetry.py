"""Telemetry decoded a message at a time or folded over a poll's batch ends the same."""

from __future__ import annotations

import dataclasses
import os
import random
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.link.telemetry import Telemetry, decode, decoded_fields


def _wire(seed: int) -> list[Any]:
    """A seeded stream of real frames, packed and parsed back by pymavlink."""
    rng = random.Random(seed)
    enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    dec = mavlink.MAVLink(None)
    makers = [
        lambda: enc.heartbeat_encode(
            10, 3, 129 if rng.random() < 0.5 else 1, rng.choice([4, 10]), 4
        ),
        lambda: enc.attitude_encode(
            rng.randrange(10**6),
            rng.uniform(-0.1, 0.1),
            rng.uniform(-0.1, 0.1),
            rng.uniform(-3, 3),
            0.01,
            -0.02,
            rng.uniform(-1, 1),
        ),
        lambda: enc.global_position_int_encode(
            rng.randrange(10**6),
            453_000_000 + rng.randrange(1000),
            90_000_000,
            100_000,
            0,
            rng.randrange(-50, 50),
            3,
            0,
            rng.choice([65535, 9000]),
        ),
        lambda: enc.sys_status_encode(
            0, 0, 0, 0, rng.randrange(20000, 25000), 120, 80, 0, 0, 0, 0, 0, 0
        ),
        lambda: enc.named_value_int_encode(rng.randrange(10**6), b"LS_TICK", rng.randrange(100)),
        lambda: enc.mission_current_encode(rng.randrange(5)),
    ]
    frames = []
    for _ in range(300):
        msg = rng.choice(makers)()
        parsed = dec.parse_buffer(bytes(msg.pack(enc)))
        assert parsed is not None
        frames.extend(parsed)
    return frames


def test_a_folded_batch_equals_one_decode_per_message() -> None:
    frames = _wire(7)
    assert {m.get_type() for m in frames} >= {"HEARTBEAT", "ATTITUDE", "NAMED_VALUE_INT"}
    one_by_one = Telemetry()
    folded = Telemetry()
    for start in range(0, len(frames), 7):  # polls of seven messages
        pending: dict[str, Any] = {}
        for i, msg in enumerate(frames[start : start + 7]):
            now_s = 0.02 * (start + i)
            one_by_one = decode(one_by_one, msg, now_s)
            pending.update(decoded_fields(msg, now_s) or {})
        folded = dataclasses.replace(folded, **pending)
        assert folded == one_by_one
    assert folded.status is not None and folded.heartbeat_t_s is not None
    assert folded.attitude is not None and folded.position is not None

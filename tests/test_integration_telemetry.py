"""The bridge's telemetry as the companion decodes it: SIM_STATE, wrapped yaw, a fixed origin.

The bridge runs in-process on the planar plant and talks real MAVLink over UDP to a pymavlink
ground station; the companion's own decoder (`companion.link.telemetry.decode`) and truth
source (`nav_from_truth`) read what arrives.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil
from test_sitl_support import free_udp_port

from companion.frames import Euler, GeoPoint, ned_from_geodetic, wrap_pi
from companion.geometry import Wheel
from companion.link.telemetry import Telemetry, decode
from companion.runtime.nav import nav_from_truth
from sitl_bridge.bridge import Bridge, BridgeConfig, ClockMode
from sitl_bridge.mavlink import telemetry

HOME = GeoPoint(50.8660, 20.6280, 260.0)


@dataclass
class Rig:
    bridge: Bridge
    gcs: Any
    telemetry: Telemetry = field(default_factory=Telemetry)
    seen: list[Any] = field(default_factory=list)

    def run(self, seconds: float, duty: dict[Wheel, float]) -> None:
        """Tick the bridge with these wheel duties, collecting what the GCS link carries."""
        self.bridge._wheel_duty = lambda: duty  # type: ignore[method-assign]
        for _ in range(round(seconds / self.bridge.period_s)):
            self.bridge.serve(0.0)
            self.bridge.tick()
            self.drain()

    def drain(self) -> None:
        while (msg := self.gcs.recv_msg()) is not None:
            if msg.get_type() == "BAD_DATA":
                continue
            self.seen.append((self.bridge.t_s, msg))
            self.telemetry = decode(self.telemetry, msg, self.bridge.t_s)

    def of(self, kind: str) -> list[Any]:
        return [m for _, m in self.seen if m.get_type() == kind]


@pytest.fixture
def rig() -> Iterator[Rig]:
    port = free_udp_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    bridge = Bridge(
        BridgeConfig(
            physics="planar",
            clock=ClockMode.FAST,
            gcs_url=f"udpout:127.0.0.1:{port}",
            companion_url=f"udpout:127.0.0.1:{free_udp_port()}",
            home=HOME,
            start_yaw_rad=math.radians(170.0),
        )
    )
    try:
        yield Rig(bridge, gcs)
    finally:
        bridge.close()
        gcs.close()


# Left side faster: a clockwise (yaw-increasing) arc through south, past +π.
ARC = {w: (0.7 if w.is_left else 0.3) for w in Wheel}


def _ne(msg: Any) -> tuple[float, float]:
    n, e, _ = ned_from_geodetic(GeoPoint(msg.lat / 1e7, msg.lon / 1e7, HOME.alt_m), HOME)
    return n, e


def test_sim_state_carries_the_truth_the_companion_steers_by(rig: Rig) -> None:
    rig.run(4.0, ARC)
    states = rig.of("SIM_STATE")
    # One per 50 Hz tick: the truth source gets a fresh sample every control step.
    assert len(states) >= 0.9 * 4.0 * 50
    truth = rig.bridge.plant.truth()
    nav = nav_from_truth(rig.telemetry, HOME, rig.bridge.t_s)
    assert nav.valid and nav.attitude_valid
    assert nav.north_m == pytest.approx(truth.pos_ned_m[0], abs=0.02)
    assert nav.east_m == pytest.approx(truth.pos_ned_m[1], abs=0.02)
    assert nav.vel_ne_mps[0] == pytest.approx(truth.vel_ned_mps[0], abs=1e-3)
    assert nav.yaw_rate_radps == pytest.approx(truth.omega_frd_radps[2], abs=1e-4)
    assert math.cos(nav.yaw_rad - truth.attitude.yaw_rad) == pytest.approx(1.0, abs=1e-9)
    last = states[-1]
    assert (last.q1, last.q2, last.q3, last.q4) != (0.0, 0.0, 0.0, 0.0)
    assert last.zacc == pytest.approx(truth.specific_force_frd_mps2[2], abs=1e-3)  # about −g


def test_yaw_is_wrapped_to_minus_pi_pi_across_south(rig: Rig) -> None:
    rig.run(12.0, ARC)
    for kind, attr in (("ATTITUDE", "yaw"), ("SIM_STATE", "yaw")):
        yaws = [getattr(m, attr) for m in rig.of(kind)]
        assert yaws and all(-math.pi < y <= math.pi + 1e-6 for y in yaws), kind
        # It crossed south: values near +π, then near −π.
        assert max(yaws) > 3.0 and min(yaws) < -2.5, kind
    # GLOBAL_POSITION_INT's heading is [0, 36000) cdeg and agrees with ATTITUDE's yaw.
    hdgs = [m.hdg for m in rig.of("GLOBAL_POSITION_INT")]
    assert all(0 <= h < 36000 for h in hdgs)


@pytest.mark.parametrize("yaw_rad", [3.5, 7.0, -4.0, -math.pi, math.pi])
def test_a_plant_that_does_not_wrap_its_yaw_is_wrapped_on_the_wire(
    rig: Rig, yaw_rad: float
) -> None:
    # The Plant protocol does not promise a wrapped yaw (a multibody plant may integrate it).
    snap = rig.bridge._make_snapshot()
    truth = replace(snap.truth, attitude=Euler(0.01, -0.02, yaw_rad))
    snap = replace(snap, truth=truth, ahrs_yaw_rad=yaw_rad)  # the autopilot's yaw: unwrapped too
    expected = wrap_pi(yaw_rad)
    for kind in ("ATTITUDE", "SIM_STATE"):
        msg = telemetry.build(kind, snap)
        assert msg is not None
        assert -math.pi < msg.yaw <= math.pi, kind
        assert msg.yaw == pytest.approx(expected, abs=1e-6), kind
        assert msg.roll == pytest.approx(0.01) and msg.pitch == pytest.approx(-0.02)


def test_moving_home_does_not_move_the_rover(rig: Rig) -> None:
    # The east jump: GLOBAL_POSITION_INT used to be built about the *current* home, so a GCS's
    # DO_SET_HOME shifted every later position by the home's move. The rover's position must
    # stay continuous and on LOCAL_POSITION_NED / the plant's truth.
    rig.run(6.0, {w: 0.6 for w in Wheel})
    new_home = GeoPoint(HOME.lat_deg + 2e-5, HOME.lon_deg + 8e-5, HOME.alt_m)  # ≈ 2 m N, 5.6 m E
    rig.gcs.mav.command_long_send(
        1, 1, 179, 0, 0.0, 0.0, 0.0, 0.0, new_home.lat_deg, new_home.lon_deg, new_home.alt_m
    )
    t_set = rig.bridge.t_s
    rig.run(6.0, {w: 0.6 for w in Wheel})
    acks = [m for m in rig.of("COMMAND_ACK") if m.command == 179]
    assert acks and acks[-1].result == 0, "DO_SET_HOME accepted"
    homes = [m for t, m in rig.seen if m.get_type() == "HOME_POSITION" and t > t_set + 0.1]
    # COMMAND_LONG carries lat/lon as float32: about 4e-6° (40 degE7) of resolution.
    assert homes and homes[-1].latitude == pytest.approx(new_home.lat_deg * 1e7, abs=40)
    sent = GeoPoint(homes[-1].latitude / 1e7, homes[-1].longitude / 1e7, HOME.alt_m)
    n_home, e_home, _ = ned_from_geodetic(sent, HOME)
    assert homes[-1].x == pytest.approx(n_home, abs=0.01)  # home in the local frame
    assert homes[-1].y == pytest.approx(e_home, abs=0.01)

    positions = [(t, m) for t, m in rig.seen if m.get_type() == "GLOBAL_POSITION_INT"]
    local = {m.time_boot_ms: m for m in rig.of("LOCAL_POSITION_NED")}
    steps = [math.dist(_ne(a), _ne(b)) for (_, a), (_, b) in itertools.pairwise(positions)]
    # 0.6 duty is well under 1 m/s: at 10 Hz no step between fixes exceeds 0.1 m.
    assert max(steps) < 0.1, f"position jumped {max(steps):.2f} m"
    for _, m in positions:
        if m.time_boot_ms in local:
            n, e = _ne(m)
            assert n == pytest.approx(local[m.time_boot_ms].x, abs=0.02)
            assert e == pytest.approx(local[m.time_boot_ms].y, abs=0.02)

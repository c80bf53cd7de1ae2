"""The `ekf` state source on real MAVLink: start gate, navigation failsafe, what it tells the GCS.

The autopilot's messages are packed by pymavlink as system 1 component 1 and parsed back; the
source's STATUSTEXT and NAMED_VALUE_FLOAT go out over a real UDP socket to a pymavlink
receiver. The rover stands still with GPS at 5 Hz, loses it (no odometry either: dead
reckoning on the IMU alone, so the uncertainty grows within seconds) and gets it back.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Iterator
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from companion import wire_units as wu
from companion.drivers.roboclaw_actuators import MotorFeedback
from companion.estimation import EstimationParams
from companion.frames import GeoPoint, geodetic_from_ned
from companion.geometry import Wheel
from companion.link.telemetry import Telemetry, decode
from companion.params import defaults
from companion.params.wiring import Actuator, ActuatorKind
from companion.runtime.ekf_source import EkfSource
from companion.wire_units import G_MPS2

HOME = GeoPoint(50.866, 20.628, 260.0)
RATE_HZ = 50
ARDUROVER_AUTO = 10
ARMED = mav.MAV_MODE_FLAG_SAFETY_ARMED | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
U16_UNKNOWN = 65535


def _parsed(msg: mav.MAVLink_message) -> Any:
    frame = msg.pack(mav.MAVLink(None, srcSystem=1, srcComponent=1))
    decoded = mav.MAVLink(None).parse_buffer(frame)
    assert decoded is not None
    return decoded[0]


def _telemetry(armed: bool, custom_mode: int) -> Telemetry:
    beat = mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_GROUND_ROVER,
        mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
        ARMED if armed else mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        custom_mode,
        mav.MAV_STATE_ACTIVE,
        3,
    )
    return decode(Telemetry(), _parsed(beat), 0.0)


@pytest.fixture
def link() -> Iterator[tuple[Any, Any]]:
    receiver = mavutil.mavlink_connection("udpin:127.0.0.1:0")
    port = receiver.port.getsockname()[1]
    sender = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=1, source_component=191
    )
    yield sender, receiver
    sender.close()
    receiver.close()


class Stand:
    """A rover standing still at the origin, heading north; GPS at 5 Hz unless `gps_on` is
    false, the wheel encoders reading zero unless `wheels_on` is false."""

    def __init__(self, source: EkfSource, telemetry: Telemetry, heard: Heard | None = None) -> None:
        self.source, self.telemetry, self.heard = source, telemetry, heard
        self.k = 0
        self.gps_on = True
        self.wheels_on = True
        self.noise = iter(
            [
                (0.8 * ((i * 7919) % 13 - 6) / 6, 0.8 * ((i * 104729) % 11 - 5) / 5)
                for i in range(10**5)
            ]
        )

    def tick(self) -> Any:
        t = self.k / RATE_HZ
        ms = round(t * 1000)
        observe = self.source.observe
        observe(_parsed(mav.MAVLink_attitude_message(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)), t)
        observe(
            _parsed(
                mav.MAVLink_highres_imu_message(
                    wu.us_from_s(t), 0.0, 0.0, -G_MPS2, 0.0, 0.0, 0.0,
                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0,
                )
            ),
            t,
        )  # fmt: skip
        if self.k % (RATE_HZ // 5) == 0 and self.gps_on:
            dn, de = next(self.noise)
            p = geodetic_from_ned(dn, de, 0.0, HOME)
            observe(
                _parsed(
                    mav.MAVLink_gps_raw_int_message(
                        wu.us_from_s(t), 3, wu.degE7_from_deg(p.lat_deg),
                        wu.degE7_from_deg(p.lon_deg), wu.mm_from_m(p.alt_m), 90, U16_UNKNOWN,
                        0, U16_UNKNOWN, 12, wu.mm_from_m(p.alt_m), 1000, 2000, 100, 0, 0,
                    )
                ),
                t,
            )  # fmt: skip
        self.k += 1
        if self.heard is not None and self.k % RATE_HZ == 0:
            self.heard.drain()
        feedback = {
            Actuator(ActuatorKind.WHEEL, w): MotorFeedback(t, 0, 0, 0.0, 0.0, 0.0) for w in Wheel
        }
        return self.source.nav(self.telemetry, HOME, t, feedback if self.wheels_on else {})

    def run(self, seconds: float) -> Any:
        nav = None
        for _ in range(round(seconds * RATE_HZ)):
            nav = self.tick()
        return nav


class Heard:
    """What a ground station receives, drained as the run goes (a loopback socket's buffer
    holds only so many datagrams)."""

    def __init__(self, receiver: Any) -> None:
        self.receiver = receiver
        self.texts: list[str] = []
        self.values: dict[str, float] = {}

    def drain(self, wait_s: float = 0.0) -> None:
        deadline = time.monotonic() + 10.0  # a wall-clock bound on the wait only
        while time.monotonic() < deadline:
            msg = self.receiver.recv_match(blocking=wait_s > 0.0, timeout=wait_s or None)
            if msg is None:
                return
            if msg.get_type() == "STATUSTEXT":
                if msg.id and msg.chunk_seq:  # a long text's next 50 characters
                    self.texts[-1] += msg.text
                else:
                    self.texts.append(msg.text)
            elif msg.get_type() == "NAMED_VALUE_FLOAT":
                self.values[msg.name] = msg.value


def _params(max_sigma_m: float = 0.5) -> EstimationParams:
    base = defaults(EstimationParams)
    health = dataclasses.replace(
        base.health, max_horizontal_sigma_m=max_sigma_m, resume_horizontal_sigma_m=0.3
    )
    return dataclasses.replace(base, health=health)


def test_the_rover_sets_off_only_once_the_fixes_have_averaged(link: tuple[Any, Any]) -> None:
    sender, receiver = link
    source = EkfSource(_params(), 0.1, sender.mav)
    heard = Heard(receiver)
    stand = Stand(source, _telemetry(True, ARDUROVER_AUTO), heard)
    nav = stand.run(0.5)
    assert source.last_status.aligned and not nav.valid  # a few fixes: not yet
    assert not source.started
    nav = stand.run(6.0)
    assert nav.valid and source.started
    assert (
        source.last_status.horizontal_sigma_m
        <= defaults(EstimationParams).health.start_horizontal_sigma_m
    )
    heard.drain(0.5)
    texts, values = heard.texts, heard.values
    assert any(t.startswith("EKF: position ready, sigma") for t in texts)
    # The state, its uncertainty and the gate test ratios, at the signal rate.
    for name in ("EST_N", "EST_E", "EST_YAW", "EST_HSIG", "EST_OK", "GPS_TR", "HDG_TR"):
        assert name in values
    assert values["EST_HSIG"] <= 0.3


def test_outage_past_the_bound_holds_then_waits_for_a_mode(link: tuple[Any, Any]) -> None:
    sender, receiver = link
    source = EkfSource(_params(max_sigma_m=0.5), 0.1, sender.mav)
    armed_auto = _telemetry(True, ARDUROVER_AUTO)
    heard = Heard(receiver)
    stand = Stand(source, armed_auto, heard)
    assert stand.run(8.0).valid
    stand.gps_on = stand.wheels_on = False
    held_at = None
    for k in range(60 * RATE_HZ):
        nav = stand.tick()
        if not nav.valid:
            held_at = k / RATE_HZ
            break
    assert held_at is not None, "the uncertainty never passed the bound"
    status = source.last_status
    assert status.horizontal_sigma_m > 0.5 and source.hold.holding
    assert "horizontal uncertainty" in status.reason and "lost" in status.reason
    stand.gps_on = stand.wheels_on = True
    nav = stand.run(3.0)
    assert source.last_status.position_ok
    assert not nav.valid and source.hold.stopped_in is not None  # waits for a mode
    stand.telemetry = _telemetry(True, 4)  # HOLD
    assert stand.run(0.1).valid
    heard.drain(0.5)
    joined = " | ".join(heard.texts)
    assert "EKF: GPS lost" in joined
    assert "companion: holding, horizontal uncertainty" in joined
    assert "companion: position fit again, stopped until a mode is set (AUTO now)" in joined
    assert "companion: mode HOLD set, position hold cleared" in joined


def test_resume_on_recovery_carries_on_when_the_position_is_fit_again() -> None:
    source = EkfSource(_params(max_sigma_m=0.5), 0.1, None, lambda: True)
    stand = Stand(source, _telemetry(True, ARDUROVER_AUTO))
    stand.run(8.0)
    stand.gps_on = stand.wheels_on = False
    stand.run(30.0)
    assert source.hold.holding
    stand.gps_on = stand.wheels_on = True
    assert stand.run(3.0).valid and not source.hold.stopped

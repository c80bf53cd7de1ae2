"""Tuning of traction control (`params/tuning/traction.yaml`)."""

from __future__ import annotations

from dataclasses import dataclass

from companion.params.schema import choice, flag, number, section

__all__ = ["SlipParams", "TractionParams"]


@dataclass(frozen=True)
class SlipParams:
    """Correction by measured slip: a wheel that spins up loses share to its neighbour."""

    enabled: bool = flag(True, "lower the share of a wheel that slips in the torque's direction")
    threshold: float = number(0.15, "", 0.0, 1.0, "slip ratio tolerated before correcting")
    gain: float = number(2.0, "", 0.0, 50.0, "share reduction per unit of slip over threshold")
    min_factor: float = number(0.3, "", 0.0, 1.0, "least a slipping wheel's share is scaled to")
    time_constant_s: float = number(0.2, "s", 0.0, 10.0, "first-order response of the correction")
    min_speed_mps: float = number(
        0.05, "m/s", 0.001, 1.0, "below this wheel and ground speed, slip is not measured"
    )


@dataclass(frozen=True)
class TractionParams:
    mode: str = choice(
        "load", ("load", "equal"), "split each side by estimated load, or equally (off)"
    )
    min_share: float = number(
        0.1, "", 0.0, 0.5, "least fraction of a side's torque any wheel keeps"
    )
    friction_coefficient: float = number(
        0.6, "", 0.05, 2.0, "usable traction: no wheel is asked for more than mu N r"
    )
    wheel_torque_max_nm: float = number(
        40.0, "N m", 0.5, 500.0, "wheel torque limit (also capped by the motor's stall torque)"
    )
    load_time_constant_s: float = number(
        0.05, "s", 0.0, 5.0, "low-pass on the load estimate before it splits torque"
    )
    load_floor: float = number(
        0.4, "", 0.0, 1.0, "least load any wheel is taken to carry, over the static share (sum/4)"
    )
    share_rate_max_per_s: float = number(
        1.5, "1/s", 0.0, 100.0, "fastest change of a side's front share; 0 means no limit"
    )
    slip: SlipParams = section(SlipParams)

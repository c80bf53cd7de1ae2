"""The companion process: one fixed-rate loop on an injected clock, wiring the cores to the world.

Each tick: read the autopilot link (telemetry, GCS parameter and mission traffic) and the motor
feedback → navigation state from the chosen source → mode following → mission or target →
control pipeline → duties to the actuators → signals to the GCS and a run-log row.

The pacing loops that drive `Runtime.tick` (real time on the rover, lockstep in SITL) are in
`companion.runtime.loops`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.clock import Clock
from companion.drivers.roboclaw_actuators import ActuatorDriver
from companion.drivers.roboclaw_link import RoboClawError
from companion.frames import GeoPoint, ned_from_geodetic
from companion.gcs.param_server import ParamServer
from companion.gcs.registry import ParamRegistry
from companion.gcs.status import Announcer, SignalSender
from companion.link.autopilot import COMPANION_COMPONENT, AutopilotLink
from companion.link.modes import Mode
from companion.link.streams import STATE_SOURCES
from companion.mission.goal import Goal, GoalKind
from companion.mission.semantics import MissionInputs
from companion.params.wiring import Actuator, ActuatorKind
from companion.runtime.behaviour import (
    Activity,
    GuidedTarget,
    Recovery,
    choose_activity,
    recovery_step,
    target_from_message,
)
from companion.runtime.coop_binding import RuntimeCoop
from companion.runtime.drive_fault import DriveFault, drive_fault_step
from companion.runtime.geofence import GeofenceService
from companion.runtime.missions import MissionService, stopped_at_target
from companion.runtime.motor_io import MotorIO
from companion.runtime.nav import AutopilotNav, NavSource, NavState, TruthNav
from companion.runtime.pipeline import ControlInputs, ControlOutput, ControlPipeline
from companion.runtime.runlog import LoopCounters, RunLog, tick_row

__all__ = ["Runtime", "RuntimeConfig"]

log = logging.getLogger(__name__)

MAV_SEVERITY_CRITICAL = 2
MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_INFO = 6
MAV_CMD_DO_REPOSITION = 192
MAV_RESULT_ACCEPTED = 0


@dataclass(frozen=True)
class RuntimeConfig:
    autopilot_url: str
    autopilot_baud: int
    lockstep: bool
    params_dir: Path
    state_source: str
    log_dir: Path | None
    overrides_path: Path | None


_RowRecord = tuple[float, LoopCounters, Any, NavState, Goal, ControlOutput, dict[Actuator, float]]


class Runtime:
    def __init__(
        self,
        config: RuntimeConfig,
        clock: Clock,
        registry: ParamRegistry,
        link: AutopilotLink,
        actuators: ActuatorDriver,
        pipeline: ControlPipeline,
        nav_source: NavSource | None = None,
        coop: RuntimeCoop | None = None,
    ) -> None:
        if config.state_source not in STATE_SOURCES:
            raise ValueError(f"state source {config.state_source!r} not one of {STATE_SOURCES}")
        self.config = config
        self.clock = clock
        self.registry = registry
        self.link = link
        self.actuators = actuators
        self.pipeline = pipeline
        if nav_source is None:
            if config.state_source == "ekf":
                raise ValueError("the ekf state source needs its NavSource (EkfSource)")
            nav_source = TruthNav() if config.state_source == "truth" else AutopilotNav()
        self.nav_source = nav_source
        sysid = self.companion.link.autopilot_sysid
        self.announcer = Announcer(link.mav)
        self.motors = MotorIO(actuators, self.announcer)
        self.params_server = ParamServer(
            link.mav,
            registry,
            sysid,
            COMPANION_COMPONENT,
            self.companion.gcs.param_burst,
            self.announcer.say,
        )
        self.signals = SignalSender(link.mav, self.companion.gcs.signal_rate_hz)
        mission = lambda: self.companion.mission  # noqa: E731 - the live set, read per use
        self.missions = MissionService(
            link.mav, sysid, COMPANION_COMPONENT, mission, self.announcer.say
        )
        self.geofence = GeofenceService(link.mav, sysid, mission, self.announcer.say)
        self.runlog = RunLog(config.log_dir / "run.csv") if config.log_dir else None
        self.coop = coop  # the drone link and the cooperative behaviours (coop_binding)
        if coop is not None:
            live = (lambda: registry.get("coop")) if "coop" in registry else None
            coop.bind(link, self.announcer.say, live)
        self.reference: GeoPoint | None = None
        self.target: GuidedTarget | None = None
        self.activity = Activity.IDLE
        self.recovery = Recovery()
        self.drive_fault = DriveFault()
        self._mode: Mode | None = None
        self._mode_since_s = 0.0
        self._last_t_s: float | None = None
        self.ticks = 0
        self.overruns = 0
        self.last_duties: dict[Actuator, float] = {}
        self.last_output: ControlOutput | None = None
        self._end_handled = False
        self._pending_row: _RowRecord | None = None  # the last tick's row, for after_answer

    @property
    def command_faults(self) -> int:
        return self.motors.command_faults

    @property
    def drive_battery_v(self) -> float:
        return self.motors.drive_battery_v

    @property
    def companion(self) -> Any:
        return self.registry.get("companion")

    @property
    def runtime_params(self) -> Any:
        return self.registry.get("runtime")

    # --- messages -----------------------------------------------------------------------------

    def dispatch(self, messages: list[Any]) -> None:
        now_s = self.clock.now_s()
        for msg in messages:
            self.params_server.on_message(msg)
            self.missions.on_message(msg, now_s)
            self.geofence.on_message(msg, now_s)
            self.nav_source.observe(msg, now_s)
            self.motors.on_message(msg)
            if self.coop is None or self.coop.on_message(msg):
                self._guided(msg, now_s)

    def _guided(self, msg: Any, now_s: float) -> None:
        if self.reference is None:
            return
        if (
            msg.get_type() in ("COMMAND_INT", "COMMAND_LONG")
            and msg.command == MAV_CMD_DO_REPOSITION
            and msg.target_component == COMPANION_COMPONENT
        ):
            self.link.mav.command_ack_send(MAV_CMD_DO_REPOSITION, MAV_RESULT_ACCEPTED)
        target = target_from_message(msg, self.reference)
        old = self.target
        if target is not None and (
            old is None or math.hypot(target[0] - old.north_m, target[1] - old.east_m) > 1e-3
        ):
            n, e = target
            self.announcer.say(MAV_SEVERITY_INFO, f"guided target {n:.1f} m N, {e:.1f} m E")
            self.target = GuidedTarget(n, e, now_s)

    # --- one tick -----------------------------------------------------------------------------

    def tick(self) -> None:
        """Read, decide, command: one control step at the clock's current time."""
        self.dispatch(self.link.poll())
        self.control()
        self.after_answer()

    def after_answer(self) -> None:
        """What nothing on the wire waits for, of the last `control`: its run-log row (after
        LS_DONE in `run_lockstep`, while the bridge steps; right after `control` in `tick`)."""
        pending, self._pending_row = self._pending_row, None
        if pending is not None and self.runlog is not None:
            self.runlog.write(tick_row(*pending, self.pipeline.signal_names))

    def control(self) -> None:
        t_s = self.clock.now_s()
        rate_hz = self.runtime_params.loop.control_rate_hz
        dt_s = 1.0 / rate_hz if self._last_t_s is None else max(t_s - self._last_t_s, 1e-6)
        self._last_t_s = t_s
        self.ticks += 1
        tel = self.link.telemetry
        self._update_reference(tel)
        reference = self.reference or GeoPoint(0.0, 0.0, 0.0)
        feedback = self.motors.feedback()
        knees = self.motors.knees()
        nav = (
            self.nav_source.nav(tel, reference, t_s, feedback)
            if self.reference
            else NavState(t_s, False)
        )
        status = tel.status
        mode = status.mode.mode if status else Mode.OTHER
        if mode is not self._mode:
            self._mode, self._mode_since_s = mode, t_s
            if status is not None:
                self.announcer.say(MAV_SEVERITY_INFO, f"companion: mode {status.mode.name}")
        if self.coop is not None:
            fence = self.geofence.fence
            self.target = self.coop.tick(t_s, nav, self.reference, mode, fence, self.target)
        armed = bool(status and status.armed)
        activity = choose_activity(
            self.link.connected, armed, mode, self.link.flavour, self._mode_since_s, self.target
        )
        resume = self.companion.failsafe.resume_on_recovery
        self.recovery, said = recovery_step(self.recovery, self.link.connected, armed, mode, resume)
        if said is not None:
            self.announcer.say(MAV_SEVERITY_WARNING, said)
        if self.recovery.stopped_in is not None and activity is not Activity.IDLE:
            activity = Activity.STOPPED
        fault = self.companion.drive_fault
        self.drive_fault, said = drive_fault_step(
            self.drive_fault,
            t_s,
            self.motors.command_failing,
            self.motors.current_error,
            armed,
            fault.max_failing_ticks,
            fault.clear_after_s,
        )
        if said is not None:
            self.announcer.say(MAV_SEVERITY_CRITICAL, f"companion: {said}")
        if self.drive_fault.faulted:
            activity = Activity.DRIVE_FAULT
        if activity is not self.activity:
            self.announcer.say(MAV_SEVERITY_INFO, f"companion: {activity.value}")
            self.pipeline.reset()
            if self.activity is Activity.MISSION:
                self.missions.stop()
            if activity is not Activity.GUIDED and mode is not Mode.GUIDED:
                self.target = None if activity is Activity.IDLE else self.target
            self.activity = activity
        goal = self._goal(activity, nav, reference, t_s)
        if self.reference is not None:
            driving = activity in (Activity.MISSION, Activity.GUIDED, Activity.RTL)
            self.geofence.tick(t_s, self.link.connected, driving, self.reference)
            goal = self.geofence.check(goal, nav.position_ne_m if nav.valid else None)
        if not nav.valid and goal.kind is GoalKind.DRIVE:
            self.announcer.say_on_change("nav", MAV_SEVERITY_WARNING, "no position: holding")
            goal = Goal(GoalKind.HOLD, None, None, 0.0, goal.acceptance_radius_m, True)
        self.motors.health(t_s, self.companion.gcs.health_interval_s)
        battery = tel.battery.voltage_v if tel.battery else math.nan
        if not battery > 0.0:
            battery = self.drive_battery_v  # the RoboClaws measure the same pack
        # The legs hold the chassis whenever the rover is armed, also through an autopilot
        # link loss (the wheels stop; the last armed state and attitude stand, so the chassis
        # does not sag onto its end stops): only a disarm lets the springs carry it.
        legs_enabled = armed
        out = self.pipeline.step(
            ControlInputs(
                t_s,
                dt_s,
                nav,
                goal,
                activity is not Activity.IDLE,
                feedback,
                battery,
                legs_enabled,
                knees.beta_rad if knees is not None else None,
                knees.t_s if knees is not None else t_s,
            )
        )
        duties = dict(out.duties)
        for actuator in duties:
            # Disarmed, in failsafe, or a person drives: wheel motors at zero whatever the
            # pipeline says; disarmed: the leg motors too.
            if (
                (actuator.kind is ActuatorKind.WHEEL and goal.kind is GoalKind.IDLE)
                or (actuator.kind is ActuatorKind.LEG and not legs_enabled)
                or activity is Activity.DRIVE_FAULT
            ):
                duties[actuator] = 0.0
        self.motors.command(duties)
        self.last_duties, self.last_output = duties, out
        self._report(t_s, nav, goal, out, duties)

    def _update_reference(self, tel: Any) -> None:
        if tel.home is not None and self.reference != tel.home:
            if self.reference is not None:
                log.info("home moved: positions now about %s", tel.home)
            self.reference = tel.home
        elif self.reference is None and tel.position is not None:
            self.reference = tel.position.point  # until HOME_POSITION arrives
        elif self.reference is None and tel.truth is not None:
            self.reference = tel.truth.point

    def _goal(self, activity: Activity, nav: NavState, reference: GeoPoint, t_s: float) -> Goal:
        radius = self.companion.mission.acceptance_radius_m
        speed = self.companion.mission.cruise_speed_mps
        hold = Goal(GoalKind.HOLD, None, None, 0.0, radius, True)
        home = (0.0, 0.0)
        if self.link.telemetry.home is not None:
            home = ned_from_geodetic(self.link.telemetry.home, reference)[:2]
        if self.link.connected:
            stop = stopped_at_target(self.last_output)
            inputs = MissionInputs(t_s, nav.position_ne_m, reference, home, stop)
            in_auto = activity is Activity.MISSION and nav.valid
            mission_goal, finished = self.missions.tick(inputs, self.link.flavour, in_auto)
            if finished and self.companion.mission.end_action == "hold_mode":
                self.link.set_mode(Mode.HOLD)
        else:
            mission_goal = None
        if activity in (Activity.IDLE, Activity.STOPPED, Activity.DRIVE_FAULT):
            return Goal(GoalKind.IDLE, None, None, 0.0, radius, True)
        if activity is Activity.MISSION:
            return mission_goal or hold
        if activity is Activity.RTL:
            return self._drive_to(home, nav, speed, radius)
        if activity is Activity.GUIDED and self.target is not None:
            t = self.target
            if t.speed_mps is not None:
                speed = min(t.speed_mps, self.companion.mission.max_speed_mps)
            return self._drive_to((t.north_m, t.east_m), nav, speed, radius, t.stop_at_target)
        return hold

    @staticmethod
    def _drive_to(
        target: tuple[float, float], nav: NavState, speed: float, radius: float, stop: bool = True
    ) -> Goal:
        near = math.hypot(target[0] - nav.north_m, target[1] - nav.east_m) <= radius
        if stop and near:
            return Goal(GoalKind.HOLD, target, None, 0.0, radius, True)
        return Goal(GoalKind.DRIVE, target, None, speed, radius, stop)

    def _report(
        self,
        t_s: float,
        nav: NavState,
        goal: Goal,
        out: ControlOutput,
        duties: dict[Actuator, float],
    ) -> None:
        if out.manoeuvre:
            self.announcer.say_on_change("manoeuvre", MAV_SEVERITY_INFO, out.manoeuvre)
        if out.faults:
            self.announcer.say_on_change("fault", MAV_SEVERITY_WARNING, "; ".join(out.faults))
        if self.signals.due(t_s):
            named = {name: out.signals.get(k, math.nan) for name, k in out.gcs_signals.items()}
            named["OVERRUNS"] = float(self.overruns)
            named["DRIVE_V"] = self.drive_battery_v
            self.signals.send(t_s, named, {"CMD_VW": (*out.command_vw, 0.0)})
        if self.runlog is None:
            return
        counters = LoopCounters(
            self.ticks,
            self.overruns,
            self.command_faults,
            self.drive_battery_v,
            self.link.connected,
            self.link.mode_name,
            self.activity.value,
        )
        self._pending_row = (t_s, counters, self.missions.state, nav, goal, out, duties)

    def close(self) -> None:
        self.after_answer()
        try:
            self.actuators.stop()
        except (RoboClawError, OSError) as e:
            # A unit already gone (unplugged, or the SITL bridge ended first): its own serial
            # timeout stops its motors; say so and close the rest.
            log.warning("could not send the final stop to the motor drives: %s", e)
        finally:
            self.actuators.close()
            if self.runlog is not None:
                self.runlog.close()
            if self.coop is not None:
                self.coop.close()
            self.link.close()

"""The SITL bridge main loop: clock, lockstep, physics, motor controllers, sensors, telemetry.

One tick of the control period T (default 1/50 s) at t_k = k T:
  1. serve the ptys and sockets (RoboClaw packets, MAVLink from the GCS and the companion);
  2. step the plant `steps_per_tick` times: each wheel's duty (RoboClaw, or the autopilot's side
     throttle when it drives the wheels) becomes armature voltage, the DC motor model gives the
     torque; the pack supplies the power;
  3. sample the sensors, feed encoders, currents, knee angles and battery back to the RoboClaws;
  4. send every telemetry message due up to t_k on both links, then LS_TICK on the companion link;
     the companion's datagram first, the GCS's after it (built while the companion computes).
Clock modes: `lockstep` waits for the companion's LS_DONE (lockstep.py), `realtime` paces to the
wall clock, `fast` free-runs. The wire format is specified in sitl_bridge/README.md.
"""

from __future__ import annotations

import logging
import select
from collections.abc import Mapping

import numpy as np
from pymavlink.dialects.v20 import common as mav

from companion.clock import ManualClock, MonotonicClock, steps_per_tick
from companion.geometry import Wheel
from companion.params import load_named, load_vehicle
from companion.params.wiring import Actuator, load_wiring
from sitl_bridge.actuation import Actuation
from sitl_bridge.battery import Battery
from sitl_bridge.bridge_config import DEFAULT_HOME, BridgeConfig, BridgeError, ClockMode
from sitl_bridge.drone.sim import DroneSim
from sitl_bridge.mavlink import lockstep as ls
from sitl_bridge.mavlink import telemetry
from sitl_bridge.mavlink.autopilot import Autopilot, SensorHealth
from sitl_bridge.mavlink.config import BridgeParams
from sitl_bridge.mavlink.links import Link, Router
from sitl_bridge.mavlink.modes import Flavour
from sitl_bridge.mavlink.streams import Scheduler
from sitl_bridge.params import SimParams
from sitl_bridge.plant_factory import make_plant
from sitl_bridge.power import PowerLedger
from sitl_bridge.roboclaw import RoboClawBus
from sitl_bridge.sensors import GpsModel, HeadingModel, ImuModel, SensorParams

__all__ = ["DEFAULT_HOME", "Bridge", "BridgeConfig", "BridgeError", "ClockMode"]

log = logging.getLogger(__name__)


POLL_S = 0.01  # longest wall-time block on input while waiting, so a stop request is seen


class Bridge:
    def __init__(self, config: BridgeConfig) -> None:
        self.config = config
        d = config.params_dir
        self.params = load_named("sim/bridge.yaml", BridgeParams, d)
        sim = load_named("sim/sim.yaml", SimParams, d)
        self.sim = sim
        self.vehicle = load_vehicle(d)
        sensors = load_named("sim/sensors.yaml", SensorParams, d)
        control_hz = config.control_rate_hz or self.params.clock.control_rate_hz
        self.period_s = 1.0 / control_hz
        self.substeps = steps_per_tick(sim.physics.rate_hz, control_hz)
        self.dt_s = self.period_s / self.substeps
        self.sim_clock = ManualClock()
        self.wall = MonotonicClock()
        seed = sim.physics.seed if config.seed is None else config.seed
        # spawn(3)'s first two children are spawn(2)'s: the IMU and GPS streams of a seed stay.
        streams = np.random.SeedSequence(seed).spawn(3)
        imu_rng, gps_rng, heading_rng = (np.random.default_rng(s) for s in streams)
        self.plant = make_plant(
            config.physics,
            self.vehicle,
            sim,
            control_hz,
            start_yaw_rad=config.start_yaw_rad,
            terrain_file=config.terrain_file,
            params_dir=d,
        )
        self.imu_model = ImuModel(sensors, imu_rng)
        self.gps_model = GpsModel(sensors, config.home, gps_rng)
        self.heading_model = HeadingModel(sensors, heading_rng)
        self.gps_period_s = 1.0 / sensors.gps.rate_hz
        self.battery = Battery(self.vehicle.battery, sim.battery.initial_soc)
        self.autopilot = Autopilot(
            config.flavour, self.params, config.home, self.wall, config.mission_capacity
        )
        rates = {
            f.upper(): getattr(self.params.telemetry, f + "_hz")
            for f in (n[:-3] for n in vars(self.params.telemetry) if n.endswith("_hz"))
        }
        self.gcs = Link("gcs", config.gcs_url, Scheduler(rates))
        self.companion = Link("companion", config.companion_url, Scheduler(rates))
        self.router = Router([self.gcs, self.companion])
        self.drone: DroneSim | None = None
        if config.drone != "none":
            flavour = Flavour(config.drone)
            self.drone = DroneSim(flavour, config.drone_url, config.home, control_hz, d)
        self.wiring = load_wiring(d / "wiring.yaml" if d is not None else None)
        self.bus = RoboClawBus(self.wiring, self.vehicle, self.wall)
        self.actuation = Actuation(self.vehicle, self.wiring, sim.battery.idle_load_w)
        if config.ports_file is not None:
            self.bus.write_ports_file(config.ports_file)
        self.lockstep = ls.Lockstep(
            config.lockstep_timeout_s or self.params.clock.lockstep_timeout_s,
            config.lockstep_retry_s or self.params.clock.lockstep_retry_s,
        )
        if config.lockstep_start not in ("hold", "run"):
            raise BridgeError(f"lockstep start {config.lockstep_start!r}: hold or run")
        self._holding = config.clock is ClockMode.LOCKSTEP and config.lockstep_start == "hold"
        self.k = 0
        self._wall_origin_s = 0.0
        self._last_heartbeat_wall_s = -1e9
        self._stop = False
        self._select_key: tuple[int | None, ...] = ()
        self._select_fds: list[int] = []
        truth = self.plant.truth()
        self.imu = self.imu_model.sample(truth)
        self.gps = self.gps_model.sample(truth)
        self.ahrs_yaw_rad = self.heading_model.sample(truth)
        self._next_gps_s = self.gps_period_s
        self._snapshot = self._make_snapshot()
        self.autopilot.snapshot = self._snapshot

    # --- the loop --------------------------------------------------------------------------------

    def stop(self) -> None:
        self._stop = True

    def run(self) -> None:
        self._wall_origin_s = self.wall.now_s()
        mode = self.config.clock
        while not self._stop:
            if self.config.duration_s is not None and self.t_s >= self.config.duration_s:
                break
            if mode is ClockMode.FAST:
                self.serve(0.0)
            elif self._holding and self.k > 0:
                self._hold_for_companion()
                continue
            elif mode is ClockMode.REALTIME or not self.lockstep.synced:
                self._pace_to(self.t_s + self.period_s)
                if mode is ClockMode.LOCKSTEP and self.lockstep.synced:
                    continue  # the companion answered while we paced: go on in lockstep
            else:
                # What the GCS is sent while the companion computes (its forwarded messages,
                # replies) goes with the next tick's GCS datagram, after LS_TICK: in order, and
                # off the companion's path (a long wait sends it at once: _wait_for_companion).
                with self.gcs.batch():
                    self._wait_for_companion()
                    stepped = self.lockstep.synced
                    if stepped:
                        self.tick()
                if not stepped:
                    self._wall_origin_s = self.wall.now_s() - self.t_s
                continue
            self.tick()

    @property
    def t_s(self) -> float:
        return self.k * self.period_s

    def _pace_to(self, t_s: float) -> None:
        while not self._stop:
            remaining = self._wall_origin_s + t_s - self.wall.now_s()
            if remaining <= 0.0:
                # Behind the wall clock (a slow physics step, a loaded host): still answer
                # what is waiting, or a companion starting up never hears its RoboClaws.
                self.serve(0.0)
                return
            self.serve(min(remaining, 0.01))
            if self.config.clock is ClockMode.LOCKSTEP and self.lockstep.synced:
                return

    def serve(self, timeout_s: float) -> None:
        """Wait up to timeout_s for input, then handle everything waiting."""
        gcs_fd, companion_fd = self.gcs.fileno(), self.companion.fileno()
        drone_fd = self.drone.fileno() if self.drone is not None else None
        key = (gcs_fd, companion_fd, drone_fd)
        if key != self._select_key:  # a TCP link (re)connected: its socket is new
            self._select_key = key
            self._select_fds = [fd for fd in key if fd is not None] + self.bus.fds()
        # Only what select found readable is read: each needless read of an idle pty or
        # socket is a system call, and serve runs several times a tick.
        readable, _, _ = select.select(self._select_fds, (), (), max(timeout_s, 0.0))
        if gcs_fd is None or companion_fd is None or gcs_fd in readable or companion_fd in readable:
            with self.gcs.batch(), self.companion.batch():  # the pass's answers: one datagram
                self._receive_mavlink(readable)
        else:
            self._receive_mavlink(readable)  # nothing to read: the signing clocks, the drone
        self.bus.serve(self.t_s, readable)

    def _receive_mavlink(self, readable: list[int] | None = None) -> None:
        """Handle every message waiting; with `readable` (what a select just found), read only
        those sockets. A link's receive drains its parser, so an unreadable socket holds no
        whole message (a partial TCP frame completes only with new bytes, which wake it)."""
        for link in (self.gcs, self.companion):
            fd = link.fileno()
            if readable is None or fd is None or fd in readable:
                for msg in link.receive():
                    self._dispatch(msg, link)
            else:
                link.refresh_signing()  # the signing timestamp follows time, read or not
        if self.drone is not None:
            drone_fd = self.drone.fileno()
            if readable is None or drone_fd is None or drone_fd in readable:
                self.drone.receive()

    def _wait_for_companion(self) -> None:
        """Serve until LS_DONE of the tick sent (or the lockstep timeout); LS_TICK again every
        retry interval meanwhile, so a lost LS_TICK or LS_DONE costs one interval."""
        rule = self.lockstep
        now_s = started_s = self.wall.now_s()
        while not self._stop and not rule.may_step(now_s):
            self.serve(rule.wait_s(now_s, POLL_S))
            self._heartbeat_while_waiting()
            now_s = self.wall.now_s()
            if now_s - started_s >= POLL_S:
                self.gcs.flush()  # a GCS reply held for the next tick waits no longer than this
            if rule.resend_due(now_s):
                self.companion.send(ls.tick_message(self.k, self.t_s))
                rule.resent(now_s)

    def _hold_for_companion(self) -> None:
        """Stand still at t_1 until the first LS_DONE; LS_TICK again every retry interval."""
        if self.lockstep.synced:
            self._holding = False
            self._wall_origin_s = self.wall.now_s() - self.t_s
            log.info("lockstep: companion answered, simulated time starts")
            return
        self.serve(POLL_S)
        self._heartbeat_while_waiting()
        now_s = self.wall.now_s()
        if now_s - self.lockstep.sent_wall_s >= (self.lockstep.retry_s or self.lockstep.timeout_s):
            # A HEARTBEAT of the current state first: whenever the companion starts listening,
            # the first LS_TICK it hears comes after one, so its first tick sees the same.
            heartbeat = telemetry.build("HEARTBEAT", self._make_snapshot())
            with self.companion.batch():
                if heartbeat is not None:
                    self.companion.send(heartbeat)
                self.companion.send(ls.tick_message(self.k, self.t_s))
            self.lockstep.sent(self.k, now_s)

    def _heartbeat_while_waiting(self) -> None:
        """HEARTBEAT at wall-time pace for the ground stations while simulated time stands.
        Not to the companion: what it hears must follow simulated time alone (determinism)."""
        period = self.params.clock.heartbeat_wall_period_s
        if self.wall.now_s() - self._last_heartbeat_wall_s >= period:
            heartbeat = telemetry.build("HEARTBEAT", self._make_snapshot())
            for link in self.router.links:
                if heartbeat is not None and link is not self.companion:
                    link.send(heartbeat)
            if self.drone is not None:
                self.drone.heartbeat()
            self._last_heartbeat_wall_s = self.wall.now_s()

    # --- one tick ------------------------------------------------------------------------------

    def tick(self) -> None:
        wheel_duty, leg_duty = self._wheel_duty(), self.actuation.leg_duties(self.bus)
        for _ in range(self.substeps):
            self.actuation.step(self.plant, self.battery, wheel_duty, leg_duty, self.dt_s)
        self.k += 1
        t_s = self.t_s
        self.sim_clock.set(t_s)
        truth = self.plant.truth()
        self.imu = self.imu_model.sample(truth)
        self.ahrs_yaw_rad = self.heading_model.sample(truth)
        if t_s + 1e-9 >= self._next_gps_s:
            self.gps = self.gps_model.sample(truth)
            self._next_gps_s += self.gps_period_s
        self.actuation.feed_back(self.plant, self.bus, self.battery.voltage_v)
        health = SensorHealth(int(self.gps.fix_type), self.battery.state.soc)
        # Everything the tick sends on a link leaves in order as one datagram (links.py),
        # LS_TICK last. The companion's datagram leaves first: what its tick k does not read
        # (the GCS telemetry) is built and sent after it, while the companion computes.
        with self.gcs.batch():
            with self.companion.batch():
                # Read what arrived during the physics first, so a slow step is never mistaken
                # for a silent client by the protocol timers (mission retries, GCS failsafe).
                self._receive_mavlink()
                for reply in self.autopilot.update(t_s, health):
                    self.router.send_reply(reply.message)
                self._snapshot = self._make_snapshot()
                self.autopilot.snapshot = self._snapshot
                built = self._send_telemetry(self.companion, {})
                if self.drone is not None:
                    self.drone.step(t_s)  # the drone's own telemetry goes out on its link
                if self.config.clock is ClockMode.LOCKSTEP:
                    self.companion.send(ls.tick_message(self.k, t_s))
            if self.config.clock is ClockMode.LOCKSTEP:
                self.lockstep.sent(self.k, self.wall.now_s())
            self._send_telemetry(self.gcs, built)  # sent before anything of step k + 1

    def _wheel_duty(self) -> dict[Wheel, float]:
        out = self.autopilot.outputs()
        duty: dict[Wheel, float] = {}
        for w in Wheel:
            side = out.left if w.is_left else out.right
            duty[w] = side if side is not None else self.bus.duty(Actuator.wheel_motor(w))
        return duty

    def _make_snapshot(self) -> telemetry.Snapshot:
        b = self.battery.state
        return telemetry.Snapshot(
            t_s=self.t_s,
            truth=self.plant.truth(),
            imu=self.imu,
            gps=self.gps,
            battery=telemetry.BatteryState(b.voltage_v, b.current_a, b.charge_used_ah, b.soc),
            home=self.autopilot.home,
            origin=self.config.home,  # the plant's NED origin; home may move, the origin not
            ahrs_yaw_rad=self.ahrs_yaw_rad,
            unix_time_s=self.params.clock.start_unix_time_s + self.t_s,
            status=self.autopilot.status(),
        )

    def _send_telemetry(
        self, link: Link, built: dict[str, mav.MAVLink_message | None]
    ) -> dict[str, mav.MAVLink_message | None]:
        """Send `link` the streams due now; `built`: the messages of this tick already built
        (for the other link), added to and returned."""
        for name in link.scheduler.due(self.t_s):
            if name not in built:
                built[name] = telemetry.build(name, self._snapshot)
            msg = built[name]
            if msg is not None:
                link.send(msg)
            if name == "HEARTBEAT":
                self._last_heartbeat_wall_s = self.wall.now_s()
        return built

    # --- routing ---------------------------------------------------------------------------------

    def _dispatch(self, msg: mav.MAVLink_message, link: Link) -> None:
        self.router.learn(msg, link)
        if ls.is_lockstep(msg):
            k = ls.done_index(msg)
            if link is self.companion and k is not None:
                self.lockstep.done(k)
            return  # never forwarded
        kind = msg.get_type()
        from_companion = link is self.companion and msg.get_srcComponent() != 1
        if from_companion and kind in ("MISSION_CURRENT", "MISSION_ITEM_REACHED"):
            # The companion drives the mission; the autopilot reports its progress as its own.
            missions = self.autopilot.missions
            repeat = kind == "MISSION_ITEM_REACHED" and missions.complete
            self.autopilot.observe(msg, from_gcs=False)
            if repeat:
                return  # the companion re-reporting the end: the autopilot has it already
            if kind == "MISSION_CURRENT":
                report = telemetry.build("MISSION_CURRENT", self._make_snapshot())
            else:
                report = mav.MAVLink_mission_item_reached_message(msg.seq)
            if report is not None:
                for each in self.router.links:
                    each.send(report)
            return
        for reply in self.autopilot.observe(msg, from_gcs=link is self.gcs):
            self.router.send_reply(reply.message)
        if self.router.is_for_autopilot(msg):
            for reply in self.autopilot.handle(msg, link.scheduler):
                # STATUSTEXT goes to every link, as ArduPilot's send_text does.
                to_all = reply.message.get_type() == "STATUSTEXT"
                self.router.send_reply(reply.message, fallback=None if to_all else link)
        self.router.forward(msg, link)

    def close(self) -> None:
        self.bus.close()
        self.gcs.close()
        self.companion.close()
        if self.drone is not None:
            self.drone.close()

    def ports(self) -> Mapping[str, str]:
        return self.bus.ports()

    @property
    def power(self) -> PowerLedger:
        """Energy per motor so far (sitl_bridge.power)."""
        return self.actuation.power

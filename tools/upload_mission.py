#!/usr/bin/env python3
"""Upload a mission file to a vehicle (or to SITL) as a ground station does, and verify it.

    tools/upload_mission.py missions/thesis_goal.plan              # SITL's GCS link, udp 14550
    tools/upload_mission.py --url serial:///dev/ttyUSB0:57600 route.waypoints
    tools/upload_mission.py --check route.waypoints                # validate only, no vehicle

1. The file is checked by `companion.missionfile` first: a malformed file is refused with the
   file, the line or item and the reason, and nothing is sent (exit 2).
2. MAVSDK reads it: a `.plan` through `MissionRaw.import_qgroundcontrol_mission` (mission,
   geofence and rally points), a `.waypoints` through `import_mission_planner_mission`. Its
   result must match the checked file item by item. MAVSDK 4.1 on ArduPilot puts a second
   home item before a `.waypoints` file's own home line; where its import differs, the checked
   items are sent instead (Mission Planner's convention: line 0 is home, sent as item 0).
3. The vehicle's current mission, fence and rally points are downloaded and kept, then the
   file's are uploaded (fence, rally, mission last, so the mission the vehicle would fly
   changes only once the rest is in). A `.plan` replaces all three, clearing a type the file
   leaves empty, as QGroundControl does; a `.waypoints` file holds a mission only.
4. Each uploaded type is downloaded and compared with what was sent. When MAVSDK's upload ends
   in TIMEOUT the download decides: the final MISSION_ACK is sent once by both firmwares and
   MAVSDK does not resend the last item, so on a lossy link the plan may be stored although
   MAVSDK gave up; if the vehicle holds what was sent, the upload stands.

If the vehicle refuses any part, the tool names the MAV_MISSION_RESULT it answered and the item
of the file it refused, then puts every type it touched back as it was (or clears it when the
old one could not be read), and checks that by downloading: ArduPilot writes items into storage
as they arrive (MissionItemProtocol_Waypoints truncates on MISSION_COUNT and replaces item by
item), so a refused upload would otherwise leave a mixture of the old and new mission.

Exit status: 0 uploaded and verified; 1 refused by the vehicle (previous plan restored);
2 the file is malformed (nothing sent); 3 no vehicle, a lost link, or a plan that could not be
restored (the vehicle may hold a partial plan: clear it before arming).
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys
from dataclasses import dataclass
from pathlib import Path

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync, MissionRawError
from mavsdk.autopilot import Autopilot
from mavsdk.logging import LogLevel, log_subscribe
from mission_transfer import TYPE_NAME, LinkError, Vehicle, from_mavsdk

from companion.missionfile import (
    MissionFileError,
    MissionFileParams,
    Plan,
    PlanType,
    load_plan_file,
)
from companion.missionfile.checks import command_name
from companion.missionfile.wire import (
    WireItem,
    compare,
    expected_upload,
    mission_result,
    origin_of,
)
from companion.params import load

log = logging.getLogger("upload_mission")

EXIT_OK, EXIT_REFUSED, EXIT_BAD_FILE, EXIT_LINK = 0, 1, 2, 3
Items = tuple[WireItem, ...]


@dataclass(frozen=True)
class Refusal:
    plan_type: PlanType
    result: str  # MAV_MISSION_RESULT name, or MAVSDK's result when the vehicle sent none
    meaning: str
    seq: int | None  # the item the vehicle last asked for before refusing
    origin: str
    command: str

    def __str__(self) -> str:
        item = (
            f" at item {self.seq} ({self.origin}, {self.command})" if self.seq is not None else ""
        )
        return f"{TYPE_NAME[self.plan_type]} refused{item}: {self.result} ({self.meaning})"


async def _import(raw: MissionRawAsync, plan: Plan, ardupilot: bool) -> dict[PlanType, Items]:
    """MAVSDK's reading of the file, checked against ours."""
    expected = {t: expected_upload(plan, t, ardupilot) for t in PlanType}
    path = str(plan.path)
    try:
        if plan.file_format == "plan":
            data = await raw.import_qgroundcontrol_mission(path)
        elif hasattr(raw, "import_mission_planner_mission"):
            data = await raw.import_mission_planner_mission(path)
        else:
            log.info("this MAVSDK has no Mission Planner importer: sending the checked items")
            return {PlanType.MISSION: expected[PlanType.MISSION]}
    except MissionRawError as exc:
        raise MissionFileError(plan.path, "", f"MAVSDK's importer: {exc.result.name}") from exc
    imported = {
        PlanType.MISSION: tuple(from_mavsdk(i, PlanType.MISSION) for i in data.mission_items),
        PlanType.FENCE: tuple(from_mavsdk(i, PlanType.FENCE) for i in data.geofence_items),
        PlanType.RALLY: tuple(from_mavsdk(i, PlanType.RALLY) for i in data.rally_items),
    }
    out: dict[PlanType, Items] = {}
    for plan_type in PlanType if plan.file_format == "plan" else (PlanType.MISSION,):
        differences = compare(expected[plan_type], imported[plan_type], strict_params=True)
        if not differences:
            out[plan_type] = imported[plan_type]
        elif plan.file_format == "waypoints":
            log.info(
                "MAVSDK's import of the %s differs from the file (%s): sending the file's items",
                TYPE_NAME[plan_type], differences[0].describe("the file gives", "MAVSDK read"),
            )  # fmt: skip
            out[plan_type] = expected[plan_type]
        else:
            raise MissionFileError(
                plan.path, TYPE_NAME[plan_type],
                "MAVSDK's importer read it differently: "
                + differences[0].describe("the file gives", "MAVSDK read"),
            )  # fmt: skip
    return out


async def _restore(
    vehicle: Vehicle, touched: list[PlanType], backup: dict[PlanType, Items | None]
) -> bool:
    """Put each touched type back as it was (or cleared); True when the download agrees."""
    ok = True
    for plan_type in touched:
        old = backup.get(plan_type)
        name = TYPE_NAME[plan_type]
        try:
            if old:
                # The first item current, as a ground station uploads it.
                result = await vehicle.upload(
                    plan_type, tuple(w.with_current(w.seq == 0) for w in old)
                )
            else:
                result = await vehicle.clear(plan_type)
            if result is not None:
                result = await vehicle.clear(plan_type)
                old = ()
            held = await vehicle.download(plan_type)
        except LinkError as exc:
            log.error("could not restore the %s: %s", name, exc)
            ok = False
            continue
        home_first = vehicle.ardupilot and plan_type is PlanType.MISSION and bool(old)
        if compare(old or (), held, home_first=home_first):
            log.error("the vehicle's %s is neither the previous one nor empty", name)
            ok = False
        elif old:
            log.warning("the vehicle's previous %s (%d items) is back in place", name, len(old))
        else:
            log.warning("the vehicle's %s is cleared (the previous one was empty or unreadable)",
                        name)  # fmt: skip
    return ok


async def _held_after_timeout(vehicle: Vehicle, plan_type: PlanType, items: Items) -> int | None:
    """None when the vehicle holds `items` although MAVSDK timed out, else -1 (a failed upload).

    Neither firmware repeats the final MISSION_ACK, and MAVSDK does not resend the last item
    when that ACK is lost: its upload ends in TIMEOUT with the plan stored. The download says
    which it was; a plan cut off mid-way differs from `items` and is restored as a refusal."""
    try:
        held = await vehicle.download(plan_type)
    except LinkError as exc:
        log.warning("%s after the upload timed out", exc)
        return -1
    home_first = vehicle.ardupilot and plan_type is PlanType.MISSION and bool(items)
    if any(d.serious for d in compare(items, held, home_first=home_first)):
        return -1
    log.warning("%s: the final MISSION_ACK was lost; the vehicle holds what was sent",
                TYPE_NAME[plan_type])  # fmt: skip
    return None


async def upload_plan(vehicle: Vehicle, plan: Plan) -> int:
    """Steps 2-4 of the module docstring; returns the exit status."""
    try:
        to_send = await _import(vehicle.raw, plan, vehicle.ardupilot)
    except MissionFileError as exc:
        print(f"upload_mission: {exc}", file=sys.stderr)
        return EXIT_BAD_FILE
    order = [t for t in (PlanType.FENCE, PlanType.RALLY, PlanType.MISSION) if t in to_send]
    backup: dict[PlanType, Items | None] = {}
    for plan_type in order:
        try:
            backup[plan_type] = await vehicle.download(plan_type)
        except LinkError as exc:
            log.warning("%s; it will be cleared if the upload is refused", exc)
            backup[plan_type] = None
    touched: list[PlanType] = []
    for plan_type in order:
        items = to_send[plan_type]
        touched.append(plan_type)
        result = await vehicle.upload(plan_type, items)
        if result == -1 and vehicle.last_mavsdk_result == "TIMEOUT":
            result = await _held_after_timeout(vehicle, plan_type, items)
        if result is not None:
            seq = vehicle.tap.requested.get(plan_type) if result >= 0 else None
            if result >= 0:
                name, meaning = mission_result(result)
            elif vehicle.last_mavsdk_result == "TIMEOUT":
                name, meaning = "TIMEOUT", "no answer through MAVSDK's retries (a lossy link)"
            else:
                name, meaning = vehicle.last_mavsdk_result, "MAVSDK's own refusal, before sending"
            origin, command = "", ""
            if seq is not None and seq < len(items):
                origin = origin_of(plan, plan_type, vehicle.ardupilot, seq)
                command = command_name(items[seq].command)
            else:
                seq = None
            refusal = Refusal(plan_type, name, meaning, seq, origin, command)
            print(f"upload_mission: {plan.path}: {refusal}", file=sys.stderr)
            restored = await _restore(vehicle, touched, backup)
            return EXIT_REFUSED if restored else EXIT_LINK
        held = await vehicle.download(plan_type)
        home_first = vehicle.ardupilot and plan_type is PlanType.MISSION and bool(items)
        differences = compare(items, held, home_first=home_first)
        for d in differences:
            (log.error if d.serious else log.warning)("%s: %s", TYPE_NAME[plan_type], d)
        if any(d.serious for d in differences):
            print(f"upload_mission: {plan.path}: the vehicle's {TYPE_NAME[plan_type]} "
                  "differs from what was sent", file=sys.stderr)  # fmt: skip
            restored = await _restore(vehicle, touched, backup)
            return EXIT_REFUSED if restored else EXIT_LINK
        if items:
            print(f"{TYPE_NAME[plan_type]}: {len(items)} items uploaded and verified")
        else:
            print(f"{TYPE_NAME[plan_type]}: none in the file; cleared on the vehicle")
    return EXIT_OK


async def run(plan: Plan, url: str, params: MissionFileParams) -> int:
    def mavsdk_log(level: LogLevel, message: str, _file: str | None, _line: int) -> bool:
        logging.getLogger("mavsdk").log(10 + 10 * int(level), "%s", message)
        return True  # not on the terminal as well

    log_subscribe(mavsdk_log)
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        system = await mavsdk.first_autopilot(timeout_s=params.upload.connect_timeout_s)
        if system is None:
            print(f"upload_mission: no autopilot heard on {url} within "
                  f"{params.upload.connect_timeout_s:g} s", file=sys.stderr)  # fmt: skip
            return EXIT_LINK
        ardupilot = await system.autopilot_type() == Autopilot.ARDUPILOT
        sysid = await system.get_system_id()
        log.info("autopilot system %d (%s)", sysid, "ArduPilot" if ardupilot else "PX4")
        vehicle = Vehicle(system, sysid, ardupilot, params.upload)
        try:
            return await upload_plan(vehicle, plan)
        except LinkError as exc:
            print(f"upload_mission: {exc}; the vehicle may hold a partial plan: check it "
                  "before arming", file=sys.stderr)  # fmt: skip
            return EXIT_LINK
        finally:
            vehicle.tap.close()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="upload_mission",
        description="Check a .plan or .waypoints file, upload it (mission, fence, rally) "
        "through MAVSDK, verify by downloading; restore the previous plan on a refusal.",
    )
    p.add_argument("file", type=Path, help="QGroundControl .plan or QGC WPL 110 .waypoints")
    p.add_argument(
        "--url",
        default="udpin://0.0.0.0:14550",
        help="MAVSDK connection URL (default: the SITL GCS link, %(default)s)",
    )
    p.add_argument("--check", action="store_true", help="only check the file; send nothing")
    p.add_argument(
        "--params",
        type=Path,
        default=None,
        help="missionfile.yaml (default: params/tuning/missionfile.yaml)",
    )
    p.add_argument("-v", "--verbose", action="count", default=0)
    args = p.parse_args(argv)
    level = (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(name)s %(levelname)s: %(message)s")
    try:
        if args.params is not None:
            params = load(args.params, MissionFileParams)
        else:
            from companion.missionfile import load_mission_file_params

            params = load_mission_file_params()
        plan = load_plan_file(args.file, params.limits)
    except (MissionFileError, ValueError) as exc:
        print(f"upload_mission: {exc}", file=sys.stderr)
        return EXIT_BAD_FILE
    counts = ", ".join(f"{TYPE_NAME[t]} {len(plan.items(t))}" for t in PlanType)
    print(f"{plan.path}: checked ({counts} items)")
    if args.check:
        return EXIT_OK
    return asyncio.run(run(plan, args.url, params))


if __name__ == "__main__":
    sys.exit(main())

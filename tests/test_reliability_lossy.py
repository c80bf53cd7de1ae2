"""Lossy links (issue 11): the proxy's channel core, and a MAVSDK mission upload that completes
through the protocol's retries with 10 % of the datagrams dropped and others reordered between
MAVSDK and the bridge.

The bridge answers as ArduPilot does (request repeated after 1 s, no repeated final ACK; see
`sitl_bridge/mavlink/mission.py`). MAVSDK (mavlink_mission_transfer_client.cpp) never resends an
item by itself: after sending one it waits 0.5 s x its 5 retries (2.5 s measured with 4.1.0)
for the next request, and each repeated request spends one of them. So an item lost, asked
again after ArduPilot's 1 s, and lost again, or a lost final ACK, ends its upload with TIMEOUT.
A ground-station user then uploads again (MAVSDK's upload replaces the whole plan, so a repeat
is harmless): the test does the same, a bounded number of times, and counts the attempts.
"""

from __future__ import annotations

import asyncio
import itertools
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_sitl_support import HOME, REPO, free_udp_port, start_bridge, stop_bridge

sys.path.insert(0, str(REPO / "tools"))
from lossy_proxy import LossyChannel, LossyProxy

DROP = 0.10
REORDER = 0.10
MISSION_ACK = 47


def is_mission_ack(datagram: bytes) -> bool:
    """A datagram that is one MAVLink 2 MISSION_ACK frame."""
    return len(datagram) > 10 and datagram[0] == 0xFD and datagram[7:10] == bytes((47, 0, 0))


def test_channel_drops_its_share_reorders_and_never_duplicates_or_loses_more() -> None:
    channel = LossyChannel(np.random.default_rng(5), DROP, REORDER)
    sent = [i.to_bytes(4, "big") for i in range(10_000)]
    out: list[bytes] = []
    for k, data in enumerate(sent):
        out += channel.push(data, now_s=k * 1e-3)
    out += channel.due(now_s=1e9)  # traffic stops: what is held goes after its hold time
    s = channel.stats
    assert s.dropped + s.passed + s.reordered == len(sent)
    assert s.dropped / len(sent) == pytest.approx(DROP, abs=0.01)
    assert len(out) == len(set(out)) == len(sent) - s.dropped  # each survivor exactly once
    order = [int.from_bytes(d, "big") for d in out]
    inversions = sum(1 for a, b in itertools.pairwise(order) if b < a)
    assert inversions >= 0.5 * s.reordered > 0


def test_channel_bounds_are_checked() -> None:
    with pytest.raises(ValueError, match="drop"):
        LossyChannel(np.random.default_rng(0), 1.0, 0.0)


@pytest.fixture
def lossy_bridge(
    tmp_path: Path, request: pytest.FixtureRequest
) -> Iterator[tuple[int, LossyProxy]]:
    """A bridge whose GCS link goes through the proxy: bridge -> proxy_port -> client_port."""
    proxy_port, client_port = free_udp_port(), free_udp_port()
    log = tmp_path / "bridge.log"
    process = start_bridge(log, proxy_port, "--home", ",".join(str(v) for v in HOME))
    drop, reorder = getattr(request, "param", (DROP, REORDER))
    proxy = LossyProxy(proxy_port, ("127.0.0.1", client_port), drop, reorder, seed=7)
    proxy.start()
    try:
        yield client_port, proxy
    finally:
        proxy.stop()
        stop_bridge(process, log)


# Uploads a ground-station user would repeat before giving up; MAVSDK results that a lossy link
# causes (everything else is the vehicle refusing the plan, and fails the test at once).
UPLOAD_ATTEMPTS = 8
LINK_FAILURES = ("TIMEOUT", "INVALID_SEQUENCE")


def _mission(n: int) -> list[Any]:
    from mavsdk.asyncio.plugins.mission_raw import MissionItem

    lat0, lon0, _ = HOME
    return [
        MissionItem(
            i, 6 if i else 0, 16, int(i == 0), 1, 0.0, 2.0, 0.0, math.nan,
            round((lat0 + 1.1e-5 * i) * 1e7), round((lon0 + 0.9e-5 * i) * 1e7), 0.0, 0,
        )
        for i in range(n)
    ]  # fmt: skip


async def _upload_as_a_user_does(mission: Any, items: list[Any]) -> list[str]:
    """Upload until MAVSDK reports success, at most UPLOAD_ATTEMPTS times; the MAVSDK results of
    the failed attempts, in order."""
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    failures: list[str] = []
    for _ in range(UPLOAD_ATTEMPTS):
        try:
            await asyncio.wait_for(mission.upload_mission(items), timeout=30.0)
            return failures
        except MissionRawError as exc:
            name = exc.result.name
            assert name in LINK_FAILURES, f"the vehicle refused the upload: {name}"
            failures.append(name)
    pytest.fail(f"no upload in {UPLOAD_ATTEMPTS} attempts: {failures}")


async def _download(mission: Any) -> list[Any]:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawError

    for _ in range(UPLOAD_ATTEMPTS):
        try:
            return list(await asyncio.wait_for(mission.download_mission(), timeout=30.0))
        except MissionRawError as exc:
            assert exc.result.name == "TIMEOUT", exc.result.name
    pytest.fail(f"no download in {UPLOAD_ATTEMPTS} attempts")


async def _mission_plugin(mavsdk: Any, client_port: int) -> Any:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    await mavsdk.add_any_connection(f"udpin://0.0.0.0:{client_port}")
    system = await mavsdk.first_autopilot(timeout_s=15.0)
    assert system is not None, "MAVSDK found no autopilot through the proxy"
    return MissionRawAsync(system)


@pytest.mark.sim
@pytest.mark.timeout(120)
def test_mavsdk_mission_upload_completes_through_10_percent_loss(
    lossy_bridge: tuple[int, LossyProxy],
) -> None:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    client_port, proxy = lossy_bridge
    items = _mission(12)

    async def main() -> tuple[list[str], list[Any]]:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as mavsdk:
            mission = await _mission_plugin(mavsdk, client_port)
            failures = await _upload_as_a_user_does(mission, items)
            return failures, await _download(mission)

    failures, back = asyncio.run(main())
    print(f"upload attempts: {len(failures) + 1} (failed: {failures or 'none'})")
    assert [(b.seq, b.command) for b in back] == [(i.seq, i.command) for i in items]
    for sent, got in zip(items, back, strict=True):
        assert abs(got.x - sent.x) <= 2 and abs(got.y - sent.y) <= 2
    # The link was really lossy both ways while the transfer ran.
    for channel in (proxy.down, proxy.up):
        assert channel.stats.dropped > 0 and channel.stats.reordered > 0
    assert proxy.up.stats.dropped / (proxy.up.stats.passed + proxy.up.stats.dropped) > 0.03


@pytest.mark.sim
@pytest.mark.timeout(60)
@pytest.mark.parametrize("lossy_bridge", [(0.0, 0.0)], indirect=True)
def test_a_lost_final_mission_ack_fails_mavsdk_although_the_plan_is_stored(
    lossy_bridge: tuple[int, LossyProxy],
) -> None:
    """ArduPilot sends the final ACK once: MAVSDK, which never repeats the last item, times out;
    the plan is stored all the same, and the user's second upload succeeds."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    client_port, proxy = lossy_bridge
    lost: list[bytes] = []
    original = proxy.down.push

    def push(data: bytes, now_s: float) -> list[bytes]:
        if is_mission_ack(data) and not lost:
            lost.append(data)
            return []  # this one datagram only
        return original(data, now_s)

    proxy.down.push = push  # type: ignore[method-assign]
    items = _mission(5)

    async def main() -> tuple[str, list[Any], list[str]]:
        from mavsdk.asyncio.plugins.mission_raw import MissionRawError

        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as mavsdk:
            mission = await _mission_plugin(mavsdk, client_port)
            with pytest.raises(MissionRawError) as first:
                await asyncio.wait_for(mission.upload_mission(items), timeout=30.0)
            stored = await _download(mission)
            return first.value.result.name, stored, await _upload_as_a_user_does(mission, items)

    first, stored, failures = asyncio.run(main())
    assert len(lost) == 1 and first == "TIMEOUT"
    assert [(b.seq, b.x, b.y) for b in stored] == [(i.seq, i.x, i.y) for i in items]
    assert failures == []  # the second upload, as a user repeats it, goes through

"""The thesis scenario end to end with 5 % of the datagrams lost between the autopilot (the
bridge) and the companion, both ways (issue 11): the mission still completes at the goal.

Runs `tools/sitl_mission.py` as a user runs it, with its bridge's companion endpoint pointed at
the lossy proxy, which forwards to the companion. The runner has no option for a relay on the
companion link, so the test wraps its bridge command line (the only change: one port).

A lost LS_TICK or LS_DONE costs one lockstep retry interval (50 ms of wall time), not the 1 s
lockstep timeout. The companion's heartbeat-loss failsafe is set for a lossy link: the autopilot
sends HEARTBEAT at 1 Hz, so with the rover's 1.5 s (one lost heartbeat trips it, and the
companion then stops until a mode is set) 5 % loss stops the mission every twenty seconds or so;
3.5 s is three heartbeats, as a telemetry radio would be configured.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest
from test_sitl_support import REPO, free_udp_port

sys.path.insert(0, str(REPO / "tools"))
import sitl_mission
from lossy_proxy import LossyProxy

THESIS = REPO / "missions" / "thesis_goal.plan"
LOSS = 0.05
LOSSY_LINK_TIMEOUT = "tuning/runtime.yaml:failsafe.autopilot_timeout_s=3.5"


@pytest.mark.sim
@pytest.mark.timeout(300)
def test_thesis_scenario_completes_with_5_percent_loss_on_the_companion_link(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    proxies: list[LossyProxy] = []
    original = sitl_mission.bridge_argv

    def through_proxy(opts: Any, plan: Any, ports: Any, run_dir: Any, hf: Any) -> list[str]:
        argv = original(opts, plan, ports, run_dir, hf)
        relay = free_udp_port()
        proxies.append(LossyProxy(relay, ("127.0.0.1", ports[1]), LOSS, 0.0, seed=5).start())
        i = argv.index("--companion")
        assert argv[i + 1] == f"udpout:127.0.0.1:{ports[1]}"
        argv[i + 1] = f"udpout:127.0.0.1:{relay}"
        return argv

    monkeypatch.setattr(sitl_mission, "bridge_argv", through_proxy)
    opts = sitl_mission.RunOptions(
        mission=THESIS,
        physics="planar",
        start_yaw_deg=180.0,  # the thesis scenario starts facing south
        run_dir=tmp_path / "run",
        progress=False,
        overrides=(LOSSY_LINK_TIMEOUT,),
    )
    try:
        result = sitl_mission.run(opts)
    finally:
        for proxy in proxies:
            proxy.stop()
    report = result.report
    assert report["completed"] is True, report
    assert report["items_reached"] == report["items_total"] >= 1
    assert report["final_error_m"] < 1.5, report
    (proxy,) = proxies
    for channel in (proxy.down, proxy.up):
        total = channel.stats.passed + channel.stats.dropped
        assert total > 1000 and channel.stats.dropped / total == pytest.approx(LOSS, abs=0.02)

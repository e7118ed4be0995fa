"""``tether bench loop --backend franka --processes split``: the hold through the daemon,
with its bare reference measured against the same server in the same run."""

from __future__ import annotations

from tests.real.standins import FrankySim
from tether.bench.franka import BARE_SECONDS, run_franka_daemon_bench


def test_the_daemon_bench_reports_the_bare_loop_on_the_same_server(franky_sim: FrankySim) -> None:
    result = run_franka_daemon_bench(
        1.0, franky_sim.host, start_franky_sim=False, processes="split"
    )
    bare, through = result["bare_loop"], result["loop"]
    assert bare["ticks"] == round(BARE_SECONDS * 1000)
    assert 0.0 < bare["command_success_rate"] <= 1.0
    assert through is not None and through["ticks"] > 0
    assert 0.0 < through["command_success_rate"] <= 1.0
    assert result["counter"]["slots"] > 0
    lone = result["lone_counter"]  # the host's reference, over the same second
    assert 900 <= lone["slots"] <= 1500 and 0 < lone["kept"] <= lone["slots"]

"""``tether bench fuzz``, short: a sim daemon fed 300 fuzzed payloads over every key it takes
neither dies, nor leaves a query unanswered, nor applies anything of them."""

from __future__ import annotations

import json

import pytest

from tether.cli import main


def test_a_short_fuzz_finds_no_crash_no_silence_and_nothing_applied(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code = main(["bench", "fuzz", "--count", "300", "--idle-s", "1", "--no-floor", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert (result["crashes"], result["unanswered"], result["misapplied"]) == (0, 0, 0), result
    assert code == 0
    assert result["count"] == 300
    srv = [key for key in result["by_key"] if key.startswith("srv/")]
    assert {"cmd/twist", "cmd/stop"} <= set(result["by_key"]) and len(srv) >= 15
    assert result["invalid_by"]["wire"] > 0 and result["invalid_by"]["value"] > 0

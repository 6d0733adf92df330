"""Behaviour regression: the Table II JSON of a fixed small protocol, recorded when the homes
became one world (the shipped chain, the starts drawn in those homes), is reproduced by today's
code.

The protocol: 3 unseen scenes (apartments 1000 and 1001, loft 2000) x 5 episodes, every method
(the default ``--methods``), both budget rules (``--budget both``), the shipped models, the
paper's 2000-view banks built in a fresh folder. The fixture was made from a clean export of
commit a5b2bc5 with

    autophoto evaluate --split apartments/1000-1001 --split lofts/2000 --episodes-per-scene 5 \\
        --bank-cache BANKS --json tests/fixtures/table2_regression.json

(``PYTHONPATH=<export>``; see table2_regression.env.json for the machine, the libraries and the
wall time). Every discrete field (steps, success, actions, poses' ints, counts, names) must match
exactly and every float to 1e-6; on the CPU and library versions the fixture recorded, the whole
JSON byte for byte (only the ``versions`` block, which records the software, is left out of it).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
FIXTURE = FIXTURES / "table2_regression.json"
MACHINE = FIXTURES / "table2_regression.env.json"
ARGS = ["evaluate", "--split", "apartments/1000-1001", "--split", "lofts/2000", "--episodes-per-scene", "5"]
TOL = 1e-6
#: fields added to the records and summaries after a fixture was made, checked for consistency and
#: left out of the comparison with it (none: this fixture holds every field of today's records)
ADDED_SINCE = ()
# what a byte-for-byte float result depends on besides the code
LIBRARIES = ("torch", "numpy", "mujoco", "scipy", "opencv-python-headless", "gymnasium", "stable-baselines3",
             "sb3-contrib")


def machine() -> dict:
    """The CPU, the thread count and the library versions the results' last bits depend on."""

    cpu = next((line.split(":", 1)[1].strip() for line in _cpuinfo() if line.startswith("model name")), None)
    libs = {}
    for dist in LIBRARIES:
        try:
            libs[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            libs[dist] = None
    return {"cpu": cpu, "arch": platform.machine(), "python": platform.python_version(),
            "torch_threads": _fresh_torch_threads(), "libraries": libs}


def _fresh_torch_threads() -> int:
    """torch's thread count in a new process, as the CLI rerun gets it (tests in this process may
    have changed their own with torch.set_num_threads)."""
    r = subprocess.run([sys.executable, "-c", "import torch; print(torch.get_num_threads())"],
                       capture_output=True, text=True, timeout=120, check=True)
    return int(r.stdout.strip())


def _cpuinfo() -> list[str]:
    try:
        return Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return []


def mismatches(want, got, where="$") -> list[str]:
    """Where ``got`` differs from ``want``: keys (and their order), lengths, types and every
    non-float exactly; floats to ``TOL``."""
    if isinstance(want, dict):
        if not isinstance(got, dict) or list(want) != list(got):
            return [f"{where}: keys {list(want)} != {list(got) if isinstance(got, dict) else type(got).__name__}"]
        return [m for k in want for m in mismatches(want[k], got[k], f"{where}.{k}")]
    if isinstance(want, list):
        if not isinstance(got, list) or len(want) != len(got):
            return [f"{where}: {len(want)} items != {len(got) if isinstance(got, list) else type(got).__name__}"]
        return [m for k, (a, b) in enumerate(zip(want, got)) for m in mismatches(a, b, f"{where}[{k}]")]
    if isinstance(want, float) and isinstance(got, float):
        return [] if abs(want - got) <= TOL else [f"{where}: {want!r} != {got!r}"]
    if type(want) is not type(got) or want != got:
        return [f"{where}: {want!r} != {got!r}"]
    return []


def versions_block(results: dict) -> str:
    """The ``versions`` block as :func:`~autophoto.evaluation.protocol.dumps_results` writes it."""
    return json.dumps(results["versions"], indent=1).replace("\n", "\n ")


def without_added(obj):
    """``obj`` without the :data:`ADDED_SINCE` fields, anywhere in it."""
    if isinstance(obj, dict):
        return {k: without_added(v) for k, v in obj.items() if k not in ADDED_SINCE}
    if isinstance(obj, list):
        return [without_added(v) for v in obj]
    return obj


@pytest.fixture(scope="module")
def rerun(tmp_path_factory) -> Path:
    """Today's code on the fixture's protocol (a fresh bank folder; the shipped models)."""
    work = tmp_path_factory.mktemp("table2")
    env = {k: v for k, v in os.environ.items() if k != "AUTOPHOTO_QUICK"}  # the fixture ran without it
    out = work / "table2.json"
    cmd = [sys.executable, "-m", "autophoto.cli", *ARGS, "--bank-cache", str(work / "banks"), "--json", str(out)]
    r = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=3600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return out


def test_fixture_is_the_protocol():
    fx = json.loads(FIXTURE.read_text(encoding="utf-8"))
    cfg = fx["config"]
    assert cfg["scenes"] == [["apartments", 1000], ["apartments", 1001], ["lofts", 2000]]
    assert cfg["episodes_per_scene"] == 5 and cfg["budget_rules"] == ["moves", "actions"]
    assert cfg["bank_size"] == 2000 and cfg["seed"] == 0
    assert set(fx["methods"]) == {"autophoto", "random", "rule-of-thirds", "greedy", "keyframe", "imitation",
                                  "greedy@actions"}
    assert all(len(recs) == 15 for recs in fx["episodes"].values())


def test_mismatches_catches_a_change():
    fx = json.loads(FIXTURE.read_text(encoding="utf-8"))
    assert mismatches(fx, json.loads(FIXTURE.read_text(encoding="utf-8"))) == []
    rec = fx["episodes"]["greedy"][0]
    for key, bad in (("steps", rec["steps"] + 1), ("success", not rec["success"])):
        changed = json.loads(json.dumps(fx))
        changed["episodes"]["greedy"][0][key] = bad
        assert mismatches(fx, changed), key
    changed = json.loads(json.dumps(fx))
    changed["episodes"]["greedy"][0]["final_score"] += 2 * TOL
    assert mismatches(fx, changed)
    changed["episodes"]["greedy"][0]["final_score"] = rec["final_score"] + TOL / 2
    assert mismatches(fx, changed) == []


@pytest.mark.slow
def test_table2_reproduces_the_fixture(rerun):
    want = json.loads(FIXTURE.read_text(encoding="utf-8"))
    got = json.loads(rerun.read_text(encoding="utf-8"))
    assert set(got["versions"]) >= set(want["versions"])
    for m, recs in got["episodes"].items():  # the fields added since: present and consistent
        assert all(r["success_scene"] == (r["final_score"] > r["scene_tau"]) for r in recs), m
        assert got["methods"][m]["all"]["success_scene_rate"] == pytest.approx(
            sum(r["success_scene"] for r in recs) / len(recs)), m
    want.pop("versions"), got.pop("versions")
    diff = mismatches(want, without_added(got))
    assert diff == [], f"{len(diff)} differences, first: " + "; ".join(diff[:10])


@pytest.mark.slow
def test_table2_byte_for_byte(rerun):
    recorded = json.loads(MACHINE.read_text(encoding="utf-8"))["machine"]
    here = machine()
    if here != recorded:
        pytest.skip(f"byte-for-byte needs the fixture's machine and libraries: recorded {recorded}, here {here} "
                    "(test_table2_reproduces_the_fixture still compares every field)")
    from autophoto.evaluation.protocol import dumps_results

    want_text = FIXTURE.read_text(encoding="utf-8")
    got_text = dumps_results(without_added(json.loads(rerun.read_text(encoding="utf-8"))))
    want, got = json.loads(want_text), json.loads(got_text)
    assert versions_block(got) in got_text
    assert got_text.replace(versions_block(got), versions_block(want)) == want_text

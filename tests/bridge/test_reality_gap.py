"""The reality-gap set (bench/reality_gap.py): ``run_parity_set`` flies the realistic SITL
free-running with the SITL options it is given, and a checkpoint on its JSBSim variant
only when asked to fly any mission."""

from __future__ import annotations

import pytest

from uavbridge.errors import CheckpointError
from uavbridge.harness.parity import run_parity_set
from uavbridge.mission import MISSIONS_DIR

VARIANT = str(MISSIONS_DIR / "variants" / "s4_aerosonde.yaml")


def test_realistic_windy_set_flies_free_running_next_to_eval():
    r = run_parity_set("s3", "apf", 1, 7, speedup=10.0, lockstep=False,
                       sitl={"fidelity": "real", "wind": 6.0, "gusts": 1.5})
    assert r["fly"]["episodes"] == 1 and len(r["fly_outcomes"]) == 1, r
    assert r["eval"]["episodes"] == 1 and len(r["eval_outcomes"]) == 1, r
    assert r["sitl_sim_s"] > 0 and r["wall_s"] > 0
    lat = r["fly_latency_ms"]  # the bridge's own delay, which free-running adds to the link's
    assert lat["episodes"] == 1 and 0 < lat["p50"] <= lat["p99"], lat


def test_checkpoint_on_its_jsbsim_variant_needs_any_mission():
    with pytest.raises(CheckpointError, match="trained for mission 's4'"):
        run_parity_set(VARIANT, "s4.pt", 1, 7, speedup=10.0, lockstep=False,
                       sitl={"fidelity": "real", "model": "jsbsim"})


def test_checkpoint_flies_its_jsbsim_variant_with_any_mission():
    pytest.importorskip("jsbsim", reason="jsbsim not installed: pip install 'uavbridge[jsbsim]'")
    r = run_parity_set(VARIANT, "s4.pt", 1, 7, speedup=10.0, lockstep=False,
                       sitl={"fidelity": "real", "model": "jsbsim"}, any_mission=True)
    assert r["mission"] == VARIANT and len(r["fly_outcomes"]) == 1, r
    assert r["fly_outcomes"][0] in ("success", "collision", "out_of_bounds", "timeout"), r


def test_the_flight_is_judged_on_the_sitls_truth_unless_told():
    kw = dict(speedup=10.0, lockstep=True, sitl={"fidelity": "real", "wind": 5.0, "gusts": 1.5})
    r = run_parity_set("s3", "apf", 1, 7, **kw)
    assert r["judge"] == "truth" and r["truth_missed"] == 0, r
    assert r["fly"]["episodes"] == 1
    t = run_parity_set("s3", "apf", 1, 7, judge="telemetry", **kw)
    assert t["judge"] == "telemetry" and t["truth_missed"] == 0, t

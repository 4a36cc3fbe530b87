from pathlib import Path

import pytest

from uavbridge.errors import MissionError
from uavbridge.mission import MISSIONS_DIR, load_mission, parse_mission, resolve_mission_path

BAD = sorted((Path(__file__).parent / "data" / "bad_missions").glob("*.yaml"))


def test_packaged_missions_are_the_papers_five_and_their_point_mass_worlds():
    assert sorted(p.stem for p in MISSIONS_DIR.glob("*.yaml")) == [
        "p3", "p4", "p5", "s1", "s2", "s3", "s4", "s5"]


def test_counts_match_the_paper():
    counts = {m: (load_mission(m).uav.count, load_mission(m).targets.count)
              for m in ("s3", "s4", "s5")}
    assert counts == {"s3": (3, 1), "s4": (6, 2), "s5": (9, 3)}


def test_name_resolves_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert load_mission("s4").name == "s4"
    assert resolve_mission_path("s4") == MISSIONS_DIR / "s4.yaml"
    assert resolve_mission_path("x/s4.yaml") == Path("x/s4.yaml")


def test_content_hash_ignores_formatting():
    text = (MISSIONS_DIR / "s3.yaml").read_text()
    a = parse_mission(text)
    b = parse_mission("# a comment\n" + text.replace("dt: 0.5", "dt: 0.50"))
    c = parse_mission(text.replace("dt: 0.5", "dt: 0.25"))
    assert a.content_hash == b.content_hash != c.content_hash


def test_unset_separation_leaves_the_hash_alone():
    # s1-s3 were trained before `targets.motion.separation` existed: their checkpoints
    # recorded the mission hash of that time, which must still match.
    import torch

    from uavbridge.sitl.physics import with_wind
    for name in ("s1", "s2", "s3"):
        meta = torch.load(Path(__file__).parents[1] / "policies" / f"{name}.pt",
                          weights_only=True)["meta"]
        assert load_mission(name).targets.motion.separation is None
        assert meta["mission_hash"] == load_mission(name).legacy_content_hash, name
        # and the same mission with weather (eval in the SITL's weather, reality_gap.py)
        windy = with_wind(load_mission(name), 5.0, 90.0, 1.5)
        assert meta["mission_hash"] == windy.legacy_content_hash, name
    text = (MISSIONS_DIR / "s4.yaml").read_text()
    assert "separation: 0.75" in text
    assert (parse_mission(text).content_hash
            != parse_mission(text.replace("separation: 0.75", "separation: 0.6")).content_hash
            != parse_mission(text.replace(",\n           separation: 0.75", "")).content_hash)


def test_corpus_is_large_enough():
    assert len(BAD) >= 20


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_mission(path):
    expect = path.read_text().splitlines()[0].removeprefix("# expect: ")
    with pytest.raises(MissionError) as e:
        load_mission(path)
    msg = str(e.value)
    assert expect in msg
    assert msg.startswith(str(path))
    assert "\n" not in msg


def test_errors_name_the_line():
    with pytest.raises(MissionError, match=r"bad\.yaml:\d+: uav\.max_speed"):
        parse_mission((MISSIONS_DIR / "s3.yaml").read_text().replace("max_speed: 0.08",
                                                                    "max_speed: -1"), "bad.yaml")


def test_missing_file_lists_packaged_missions():
    with pytest.raises(MissionError, match="no such mission file.*s1, s2, s3, s4, s5"):
        load_mission("s9")


@pytest.mark.parametrize("path", BAD[:3], ids=[p.stem for p in BAD[:3]])
def test_cli_bad_mission_is_one_line_exit_2(path, capsys):
    # in this process (main() is all the console script runs); tests/test_cli.py checks a
    # real process's stderr for tracebacks
    from uavbridge.cli import main
    assert main(["sim", "--mission", str(path), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert str(path) in err


def test_calm_variant_is_s4_in_calm_air():
    # missions/variants/s4_calm.yaml: the world of `sitl --wind 0 --gusts 0`; an s4 policy's
    v, s4 = load_mission(MISSIONS_DIR / "variants" / "s4_calm.yaml"), load_mission("s4")
    assert v.flight_hash == s4.flight_hash and v.content_hash != s4.content_hash
    assert v.world.wind.speed.max == 0.0 and v.world.wind.gusts.max == 0.0
    assert v.sensors is None  # the sensors' and link's default ranges

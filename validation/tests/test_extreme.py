"""The extreme configurations of docs/scenes/extreme/ through the release `drape run`: every case's property
holds (see cases/extreme.py for what each one measures)."""

import pytest

from cases import extreme


@pytest.fixture(scope="module")
def results(drape, tmp_path_factory):
    return extreme.run_all(drape, tmp_path_factory.mktemp("extreme"))


def test_every_extreme_scene_is_covered(results):
    scenes = {p.name for p in extreme.SCENES.glob("*.toml")}
    covered = {r["scene"].rsplit("/", 1)[-1] for r in results}
    assert covered == scenes


def test_every_record_has_the_keys_the_stability_doc_renders(results):
    for r in results:
        assert set(r) == {"name", "scene", "what", "requirement", "outcome", "passed"}
        assert all(isinstance(r[k], str) and r[k] for k in ("name", "scene", "what", "requirement", "outcome"))


@pytest.mark.parametrize("name", [c[0] for c in extreme.CASES])
def test_extreme_case_passes(results, name):
    r = next(r for r in results if r["name"] == name)
    assert r["passed"], f"{r['name']} ({r['scene']}): {r['outcome']}; required: {r['requirement']}"

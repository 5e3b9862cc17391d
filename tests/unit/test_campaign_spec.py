"""Campaign specs: YAML and command-line matrices expand into cells, seeds and jobs; bad specs fail early."""

from __future__ import annotations

from pathlib import Path

import pytest
from picker_core.resources import config_file
from picker_eval.campaign import jobs as jobs_mod
from picker_eval.campaign import spec as spec_mod
from picker_eval.campaign.spec import Overrides, SpecError, build, from_argv, load


def _doc(**kw: object) -> dict[str, object]:
    d: dict[str, object] = {"name": "t", "base": {"scenario": "lab_box"}, "seed": 7, "seeds": 2}
    d.update(kw)
    return d


def test_matrix_is_the_cross_product_with_keys_from_the_varied_axes() -> None:
    s = build(_doc(matrix={"controller": ["shi_p", "mehta_tsmc"], "global": ["stereo", "both"], "rtf": [1.0]}))
    assert [c.key for c in s.cells] == ["controller-shi_p_global-stereo", "controller-shi_p_global-both",
                                         "controller-mehta_tsmc_global-stereo", "controller-mehta_tsmc_global-both"]
    assert all(c.seeds == (7, 8) for c in s.cells)
    assert s.varied == ("controller", "global")  # rtf has one value: not a column
    args = s.cells[3].settings.harvest_args(8)
    assert args == ["--scenario", "lab_box", "--seed", "8", "--rtf", "1", "--controller", "mehta_tsmc",
                    "--global", "both"]


def test_set_and_param_axes_append_to_the_base_lists() -> None:
    s = build(_doc(base={"scenario": "lab_hanger", "set": ["arrangement=1"]},
                   matrix={"param": [[], ["arm_servo:gains=k_waist=0.8"]], "set": ["realism.camera.read_noise_e=8"]}))
    assert len(s.cells) == 2
    assert s.cells[0].settings.set == ("arrangement=1", "realism.camera.read_noise_e=8")
    assert s.cells[1].settings.param == ("arm_servo:gains=k_waist=0.8",)
    assert s.cells[1].settings.harvest_args(7)[-2:] == ["--param", "arm_servo:gains=k_waist=0.8"]


def test_listed_cells_take_their_own_seeds_and_feed_a_bench_group() -> None:
    s = build(_doc(seed=10, seeds=3, cells=[
        {"key": "gh", "scenario": "greenhouse_tomato"},
        {"key": "h0", "bench": "lab_hanger", "scenario": "lab_hanger", "set": ["arrangement=0"], "seeds": 1},
        {"key": "h4", "bench": "lab_hanger", "scenario": "lab_hanger", "set": ["arrangement=4"], "seeds": 1,
         "seed_offset": 4}],
        benchmarks=[{"key": "stereo", "module": "stereo"}, {"key": "sim2", "module": "sim", "args": ["--x", 2]}]))
    assert [(c.key, c.seeds) for c in s.cells] == [("gh", (10, 11, 12)), ("h0", (10,)), ("h4", (14,))]
    assert s.benchmarks[1] == spec_mod.Benchmark("sim2", "sim", ("--x", "2"))
    only = build(s_doc := _doc(seed=10, cells=[{"key": "gh"}, {"key": "h0", "bench": "lab_hanger"},
                                              {"key": "h1", "bench": "lab_hanger"}],
                               benchmarks=[{"key": "stereo"}]), Overrides(only=("lab_hanger",)))
    assert [c.key for c in only.cells] == ["h0", "h1"] and not only.benchmarks
    with pytest.raises(SpecError, match=r"--only: unknown key\(s\) \['nope'\]"):
        build(s_doc, Overrides(only=("nope",)))


@pytest.mark.parametrize("doc,message", [
    (_doc(colour="red"), r"unknown key\(s\) \['colour'\]"),
    (_doc(base={"scenario": "lab_box", "controler": "shi_p"}), r"spec.base.controler: unknown setting"),
    (_doc(matrix={"controller": ["shi_p", "pid"]}), r"spec.matrix.controller: 'pid' is not one of"),
    (_doc(matrix={"controller": []}), r"empty list"),
    (_doc(base={"scenario": "lab_box", "set": ["arrangement"]}), r"spec.base.set: expected PARAM=VALUE"),
    (_doc(base={"scenario": "lab_box", "param": ["k_waist=1"]}), r"expected NODE:NAME=VALUE"),
    (_doc(seeds=0), r"spec.seeds: expected an integer >= 1"),
    (_doc(retries=2, matrix={"controller": "shi_p"}), r"retries: 0 or 1"),
    (_doc(name="../x"), r"spec.name"),
    (_doc(cells=[{"key": "a"}, {"key": "a"}]), r"\['a'\] appear twice"),
    (_doc(cells=[{"key": "a", "seed": 3}]), r"spec.cells\[0\]: unknown key\(s\) \['seed'\]"),
    (_doc(), r"nothing to run"),
    (_doc(matrix={"rtf": [-1]}), r"rtf: expected a number >= 0"),
    (_doc(report="html", matrix={"controller": "shi_p"}), r"spec.report: 'html' is not one of bench_all"),
])
def test_bad_specs_are_refused_naming_the_key(doc: dict[str, object], message: str) -> None:
    with pytest.raises(SpecError, match=message):
        build(doc)


def test_command_line_matrix_and_its_stable_name() -> None:
    ov = Overrides(seed=7, seeds=2)
    s = from_argv("lab_box", {"controller": "shi_p,mehta_tsmc", "global": None, "realism": None, "rtf": None},
                  ["arrangement=1"], [], ov)
    assert [c.key for c in s.cells] == ["controller-shi_p", "controller-mehta_tsmc"]
    assert s.cells[0].seeds == (7, 8) and s.cells[0].settings.set == ("arrangement=1",)
    again = from_argv("lab_box", {"controller": "shi_p,mehta_tsmc"}, ["arrangement=1"], [], ov)
    assert s.name == again.name == "lab_box_controller-shi_p-mehta_tsmc_s7x2"
    assert from_argv("lab_box", {}, [], [], Overrides(name="mine")).name == "mine"
    with pytest.raises(SpecError, match="--rtf: expected numbers"):
        from_argv("lab_box", {"rtf": "fast"}, [], [], ov)


def test_jobs_have_stable_run_ids_and_a_run_name_per_attempt() -> None:
    s = build(_doc(matrix={"controller": ["shi_p", "mehta_tsmc"]}, benchmarks=[{"key": "stereo"}], timeout=600))
    js = jobs_mod.expand(s)
    assert [j.run_id for j in js] == ["bench/stereo", "controller-shi_p/s7", "controller-shi_p/s8",
                                      "controller-mehta_tsmc/s7", "controller-mehta_tsmc/s8"]
    assert [j.order for j in js] == list(range(5))
    h = js[1]
    assert h.run_name("t", 1) != h.run_name("t", 2)
    p = h.payload(s, 2, "/root")
    assert p["argv"][-2:] == ["--timeout", "600"] and "--run" not in p["argv"] and p["attempt"] == 2
    assert p["deadline_s"] > p["timeout_s"]
    b = js[0].payload(s, 1, "/root")
    assert b["module"] == "stereo" and b["argv"] == ["--seed", "7"]


def test_the_shipped_specs_load() -> None:
    gh = load(config_file("campaigns/greenhouse_controllers.yaml"))
    assert [c.settings.controller for c in gh.cells] == ["shi_p", "mehta_tsmc"]
    assert all(len(c.seeds) == 15 and c.seeds == gh.cells[0].seeds for c in gh.cells)
    box = load(config_file("campaigns/lab_box_laws.yaml"))
    assert len(box.cells) == 2 and all(len(c.seeds) == 2 for c in box.cells)
    ba = load(config_file("campaigns/bench_all.yaml"), Overrides(seed=5, seeds=2))
    assert ba.report == "bench_all"
    assert {b.key for b in ba.benchmarks} == {"sim", "stereo", "depth", "servo", "grasp", "record"}
    hanger = [c for c in ba.cells if c.bench == "lab_hanger"]
    assert [c.seeds for c in hanger] == [(5,), (6,), (7,), (8,), (9,)]  # arrangement k on seed SEED+k
    assert [c.settings.set for c in hanger] == [(f"arrangement={k}",) for k in range(5)]
    assert ba.cell("harvest").seeds == (5, 6)


def test_an_unreadable_spec_is_a_spec_error(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="cannot read"):
        load(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(SpecError, match="not valid YAML"):
        load(bad)


def test_local_checks_refuse_what_this_checkout_cannot_run_before_any_job() -> None:
    from picker_eval.campaign.run import check_local

    for name in ("lab_box_laws", "greenhouse_controllers", "bench_all"):
        check_local(load(config_file(f"campaigns/{name}.yaml")))  # scenarios and benchmark modules present
    with pytest.raises(SpecError, match="benchmark x: no module picker_eval.bench.no_such_bench"):
        check_local(build({"name": "x", "benchmarks": [{"key": "x", "module": "no_such_bench"}]}))
    with pytest.raises(SpecError, match="no scenario 'no_such_place'"):
        check_local(build({"name": "x", "base": {"scenario": "no_such_place"}, "matrix": {"controller": ["shi_p"]}}))

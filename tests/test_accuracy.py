"""A scene that asks for an accuracy: the settings it leaves out are chosen, reported under
"chosen", and the tolerance is met (docs/study.md)."""
import dataclasses
import json
import tomllib

import numpy as np
import pytest

from conftest import run_cli as run
from shellbody.analysis.accuracy import (BUDGET, MAX_REFINEMENTS, MESH_SHARE, NEAR_PAIR, UNESTIMATED_MESH,
                                         MODES, SPLIT, Choice, choose_mesh, choose_step, densities, load_bandwidth,
                                         mesh_label, observed_order, refined_modes, split_too_often, step_budget)
from shellbody.analysis.transient import Transient
from shellbody.errors import SolveError
from shellbody.output.accurate_run import monolithic_mesh_pilots
from shellbody.output.chosen_scene import absolute_files
from shellbody.scene.loader import load_scene, shipped_scene

ACCURATE = shipped_scene("double_pendulum_accuracy")


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))


def scene_file(tmp_path, edit=lambda s: s):
    path = tmp_path / "scene.toml"
    path.write_text(edit(ACCURATE.read_text()))
    return path


def test_the_loads_bandwidth_is_the_drives_frequency():
    assert load_bandwidth(load_scene(ACCURATE), 1.0) == pytest.approx(4.0, abs=1.0)   # M0 sin(8 pi t)


def stated_mesh(s):
    return s.replace('generator = "cylinder_sector"', 'generator = "cylinder_sector"\nN = 39\nM = 10')


def test_a_short_run_chooses_its_settings_and_meets_the_tolerance(capsys, tmp_path):
    path = scene_file(tmp_path, stated_mesh)   # the mesh's error is not estimated: compare on the same mesh
    code, out, err = run(capsys, "run", str(path), "--end", "0.1", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    chosen = {c["setting"]: c["value"] for c in json.loads(out)["chosen"]["settings"]}
    assert chosen["shell.basis"] == "craig-bampton" and chosen["shell.modes"] >= 2 and chosen["step"] > 0
    data = np.genfromtxt(tmp_path / "out" / "timeseries.csv", delimiter=",", names=True)
    reference = Transient(load_scene(path), end=0.1, step=1e-4, modes=10, basis="craig-bampton")
    rows = np.array([[r.t, r.values["shell_angle"], r.values["plate_angle"]] for r in reference.steps()])
    measured = max(np.abs(data[p] - np.interp(data["t"], rows[:, 0], rows[:, 1 + k])).max()
                   for k, p in enumerate(("shell_angle", "plate_angle")))
    print(f"\nchosen {chosen}; measured error {measured:.2e} rad against h = 1e-4 s, 10 Craig-Bampton modes")
    assert measured <= 1e-3


def test_the_scene_with_the_choice_stated_runs_without_pilots_and_gives_the_result(capsys, tmp_path):
    """chosen_scene.toml states every chosen setting (the mesh's N and M too) and no [accuracy];
    `run` of it, from another folder, makes no pilot and reproduces the request's result."""
    code, out, err = run(capsys, "run", str(scene_file(tmp_path)), "--end", "0.05", "--json", "--out",
                         str(tmp_path / "asked"))
    assert code == 0, err
    chosen = json.loads(out)["chosen"]
    pinned = tmp_path / "asked" / "chosen_scene.toml"
    assert chosen["scene"] == str(pinned)
    data = tomllib.loads(pinned.read_text())
    settings = {c["setting"]: c["value"] for c in chosen["settings"]}
    shell = data["bodies"]["shell"]
    assert "accuracy" not in data and shell["modes"] == settings["shell.modes"]
    assert shell["basis"] == settings["shell.basis"]
    assert data["simulation"]["step"] == settings["step"] and data["simulation"]["end"] == 0.05
    scene = load_scene(pinned)
    assert scene.accuracy is None and {"modes", "basis", "mesh"} <= scene.bodies["shell"].stated
    mesh = shell["mesh"]
    scales = chosen["refinements"][-1]["mesh_scale"]
    assert (mesh["N"], mesh["M"]) == (8 * scales["N"], 8 * scales["M"])   # the generator's own 8 x 8, refined
    code, out, err = run(capsys, "run", str(pinned), "--json", "--out", str(tmp_path / "pinned"))
    assert code == 0, err
    assert "chosen" not in json.loads(out)
    a, b = (np.genfromtxt(tmp_path / d / "timeseries.csv", delimiter=",", names=True) for d in ("asked", "pinned"))
    for p in ("shell_angle", "plate_angle", "shell_stress"):
        assert np.array_equal(a[p], b[p])


def test_the_chosen_scene_names_the_files_of_the_scene_absolutely(tmp_path):
    """Written beside the results, it must still find the meshes and FMUs the scene names
    relative to its own folder (an absolute name stays as it is)."""
    data = {"bodies": {"a": {"mesh": {"file": "a.msh"}, "fmu": "fmus/a.fmu"}, "b": {"kind": "rigid"}},
            "fmus": [{"name": "ctrl", "file": "ctrl.fmu"}, {"name": "abs", "file": "/opt/x.fmu"}]}
    absolute_files(data, tmp_path)
    assert data["bodies"]["a"] == {"mesh": {"file": str(tmp_path / "a.msh")}, "fmu": str(tmp_path / "fmus/a.fmu")}
    assert [f["file"] for f in data["fmus"]] == [str(tmp_path / "ctrl.fmu"), "/opt/x.fmu"]


def static_request(tmp_path, relative: float, keep_n: bool = False):
    text = shipped_scene("scordelis_lo").read_text()
    if not keep_n:
        text = "\n".join(line for line in text.splitlines() if not line.startswith("N = "))
    path = tmp_path / "roof.toml"
    path.write_text(text + f'\n[accuracy]\nprobes = ["deflection"]\nrelative = {relative}\n')
    return path


def test_static_refines_the_mesh_together_until_the_deflection_is_within_the_tolerance(capsys, tmp_path):
    """Scordelis-Lo within 2%: N and M doubled together until the last change, first order, is
    within 0.9 of it; the deflection then within 2% of the shear-deformable 0.3020, and the
    chosen scene gives it again in one solve."""
    code, out, err = run(capsys, "static", str(static_request(tmp_path, 0.02)), "--json", "--out", str(tmp_path / "o"))
    assert code == 0, err
    summary = json.loads(out)
    chosen = summary["chosen"]
    assert [r["mesh_scale"] for r in chosen["pilots"]] == [{}, {"N": 2.0, "M": 2.0}, {"N": 4.0, "M": 4.0}]
    assert chosen["settings"][0]["value"] == "N x 4, M x 4" and chosen["refinements"][-1]["ratio"] <= BUDGET
    deflection = -summary["probes"]["deflection"]
    assert abs(deflection - 0.3020) <= 0.02 * 0.3020
    assert deflection == -chosen["pilots"][-1]["values"]["deflection"]   # the chosen mesh's solve is the result
    pinned = tmp_path / "o" / "chosen_scene.toml"
    assert "accuracy" not in tomllib.loads(pinned.read_text())
    code, out, err = run(capsys, "static", str(pinned), "--json", "--out", str(tmp_path / "again"))
    assert code == 0, err
    again = json.loads(out)
    assert "chosen" not in again and again["probes"]["deflection"] == summary["probes"]["deflection"]


def test_a_static_request_beyond_the_refinements_allowed_is_refused_saying_what_to_do(capsys, tmp_path):
    """Two densities doubled together count twice: 3 doublings (64 times the cells), then the
    refusal, not a solve on millions of triangles."""
    code, out, err = run(capsys, "static", str(static_request(tmp_path, 0.001)), "--out", str(tmp_path / "o"))
    assert code == 2 and f"doubling the mesh {MAX_REFINEMENTS // 2} times, to N x 8, M x 8" in err
    assert "state the mesh's N and M to go finer, or ask for a larger tolerance" in err


def test_modes_says_it_does_not_choose_the_mesh_of_an_accuracy_scene(capsys, tmp_path):
    code, out, err = run(capsys, "modes", str(ACCURATE), "--count", "1", "--out", str(tmp_path))
    assert code == 0 and "`modes` does not choose a mesh for [accuracy]" in err and "shell on the generator's" in err
    code, out, err = run(capsys, "modes", str(ACCURATE), "--count", "1", "--mesh", "8", "--out", str(tmp_path))
    assert code == 0 and "does not choose" not in err


def test_static_keeps_a_stated_mesh_and_solves_once(capsys, tmp_path):
    code, out, err = run(capsys, "static", str(static_request(tmp_path, 0.02, keep_n=True)), "--json", "--out",
                         str(tmp_path / "o"))
    assert code == 0, err
    chosen = json.loads(out)["chosen"]
    assert chosen["settings"][0]["value"] == "as given" and len(chosen["pilots"]) == 1


def test_build_fmu_refuses_a_scene_whose_accuracy_table_leaves_the_body_to_a_run(capsys, tmp_path):
    code, out, err = run(capsys, "build-fmu", str(ACCURATE), "--body", "shell", "--output", str(tmp_path / "s.fmu"))
    assert code == 2 and "leaves body 'shell's modes, basis, mesh to be chosen by a run" in err
    assert "writes chosen_scene.toml beside its results; build the FMU from that scene" in err
    assert not (tmp_path / "s.fmu").exists()


def test_settings_the_scene_states_are_kept(capsys, tmp_path):
    path = scene_file(tmp_path, lambda s: stated_mesh(s).replace('element = "ecss-mitc3"', 'element = "ecss-mitc3"\nmodes = 3')
                      .replace("rho_inf = 0.9", "rho_inf = 0.9\nstep = 2e-3"))
    code, out, err = run(capsys, "run", str(path), "--end", "0.02", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    settings = json.loads(out)["chosen"]["settings"]
    assert [c["setting"] for c in settings] == ["shell.basis", "mesh", "step"]
    assert settings[1]["value"] == "as given"
    assert settings[2] == {"setting": "step", "value": 2e-3, "why": "given"}


def test_a_mesh_left_out_is_refined_until_its_estimated_error_is_within_its_share_of_the_tolerance(capsys, tmp_path):
    path = scene_file(tmp_path, lambda s: s.replace("rho_inf = 0.9", "rho_inf = 0.9\nstep = 2e-3")
                      .replace("tolerance = 1e-3", "tolerance = 1e-4"))
    code, out, err = run(capsys, "run", str(path), "--end", "0.05", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    chosen = json.loads(out)["chosen"]
    mesh, levels = chosen["settings"][-2], chosen["refinements"]
    assert mesh["setting"] == "mesh" and mesh["value"] == mesh_label(densities(levels[-1]["mesh_scale"]))
    assert MODES in levels[0]["shares"]   # the modes left out are refined like a density
    assert levels[-1]["ratio"] <= MESH_SHARE and all(r["ratio"] > MESH_SHARE for r in levels[:-1])   # the first within
    for before, after in zip(levels, levels[1:]):   # each level doubled the density with the largest share
        doubled = [d for d in after["mesh_scale"] if after["mesh_scale"][d] == 2 * before["mesh_scale"][d]]
        assert doubled == [max(before["shares"], key=lambda d: max(before["shares"][d].values()))]
    assert levels[-1]["mesh_scale"]["N"] > levels[-1]["mesh_scale"]["M"]   # around the arc is where it errs


def test_the_mesh_chosen_needs_no_pilot_finer_than_itself_along_its_last_doubling():
    """Probes with a known mesh error, second order around the arc (N) and first order along the
    hinge (M): Richardson from the last doubling's pair stops at the mesh it allows."""
    t = np.linspace(0.0, 1.0, 201)
    ran = []

    def execute(h, scales):
        ran.append(dict(scales))
        n, m = 16 * scales.get("N", 1.0), 10 * scales.get("M", 1.0)
        wrong = 1.0 / n ** 2 * t + 1e-3 / m * t ** 2
        return {"t": t, "shell_angle": np.sin(t) + wrong, "plate_angle": np.cos(t) - wrong}

    scene = load_scene(ACCURATE)   # 1e-3 rad: N x 2 leaves 9.8e-4 + 1e-4 rad, N x 4 2.4e-4 + 1e-4
    choice, levels, scales, series = choose_mesh(scene, 1e-3, execute(1e-3, {"N": 1.0, "M": 1.0}), execute)
    assert scales == {"N": 4.0, "M": 1.0, MODES: 1.0} and choice.value == mesh_label(densities(scales))
    assert max(s["N"] for s in ran) == 4.0   # the N x 8 pilot a share measured on N x 4 would need is not run
    assert "N" in levels[-1]["predicted"] and levels[-1]["ratio"] <= MESH_SHARE
    assert np.allclose(series["shell_angle"], execute(1e-3, scales)["shell_angle"])
    # errors that are exact powers of the cell size: Richardson estimates them exactly
    assert levels[-1]["estimated_error"]["shell_angle"] == pytest.approx(1.0 / 64 ** 2 + 1e-3 / 10, rel=1e-9)
    assert step_budget(scene, levels) == pytest.approx(BUDGET - (1.0 / 64 ** 2 + 1e-3 / 10) / 1e-3)


def test_a_stale_share_is_measured_from_the_coarser_side_and_no_pilot_runs_twice():
    """Second order around the arc, first along the hinge, refined in turns: where the sum allows
    the mesh, a density refined before is measured again from the pilot with it halved, so no
    pilot is finer than the chosen mesh along it, and each pilot runs once."""
    t = np.linspace(0.0, 1.0, 201)
    ran = []

    def execute(h, scales):
        ran.append((scales.get("N", 1.0), scales.get("M", 1.0), scales.get(MODES, 1.0)))
        n, m = 16 * scales.get("N", 1.0), 10 * scales.get("M", 1.0)
        wrong = (3.0 / n ** 2 + 0.01 / m) * t
        return {"t": t, "shell_angle": np.sin(t) + wrong, "plate_angle": np.cos(t) - wrong}

    scene = load_scene(ACCURATE)
    choice, levels, scales, series = choose_mesh(scene, 1e-3, execute(1e-3, {}), execute)
    assert scales == {"N": 8.0, "M": 4.0, MODES: 1.0}
    assert max(m for n, m, _ in ran) == 4.0 and (8.0, 2.0, 1.0) in ran   # M's share at N x 8 from M x 2
    assert len(ran) == len(set(ran))
    assert levels[-1]["estimated_error"]["shell_angle"] == pytest.approx(3.0 / 128 ** 2 + 0.01 / 40, rel=1e-9)


def test_modes_left_out_are_doubled_where_their_share_is_the_largest():
    """Probes whose error is the modes' alone, 2e-3 / m^2 rad with m modes: the 2 modes of the
    cutoff are doubled once (their share from the 2 / 4 pair, 7.5e-4 rad, is over MESH_SHARE), and
    the chosen modes say so."""
    t = np.linspace(0.0, 1.0, 201)

    def execute(h, scales):
        wrong = 2e-3 / (2 * scales.get(MODES, 1.0)) ** 2 * t
        return {"t": t, "shell_angle": np.sin(t) + wrong, "plate_angle": np.cos(t)}

    scene = load_scene(ACCURATE)
    choices = [Choice("shell.modes", 2, "0 free-free modes below the cutoff, at least 2")]
    choice, levels, scales, series = choose_mesh(scene, 1e-3, execute(1e-3, {}), execute)
    assert scales == {"N": 1.0, "M": 1.0, MODES: 2.0} and choice.value == "N x 1, M x 1"
    assert levels[0]["shares"][MODES]["shell_angle"] == pytest.approx(7.5e-4)
    (modes,) = refined_modes(choices, scales)
    assert modes.value == 4 and "doubled to 4 by the pilots" in modes.why


def test_the_modes_are_doubled_first_where_that_alone_is_enough():
    """Around the arc (N) errs most, 4.0e-4 rad, the modes 3.6e-4: doubling the modes alone
    (1.8e-4 left) brings the sum within MESH_SHARE, so they are doubled and the mesh is kept."""
    t = np.linspace(0.0, 1.0, 201)

    def execute(h, scales):
        n, m = 16 * scales.get("N", 1.0), 2 * scales.get(MODES, 1.0)
        wrong = (0.0683 / n ** 2 + 9.6e-4 / m ** 2) * t
        return {"t": t, "shell_angle": np.sin(t) + wrong, "plate_angle": np.cos(t)}

    scene = load_scene(ACCURATE)
    choice, levels, scales, series = choose_mesh(scene, 1e-3, execute(1e-3, {}), execute)
    first = levels[0]["shares"]
    assert first["N"]["shell_angle"] > first[MODES]["shell_angle"]   # N's share is the largest
    assert scales == {"N": 1.0, "M": 1.0, MODES: 2.0} and levels[-1]["ratio"] <= MESH_SHARE


def test_a_mesh_that_never_gets_within_its_share_is_refused_saying_what_to_do():
    """An error that falls by 2^0.1 a doubling: after MAX_REFINEMENTS the request is refused, naming
    the way out, not run on a mesh that misses."""
    t = np.linspace(0.0, 1.0, 201)

    def execute(h, scales):
        wrong = 0.05 / (16 * scales.get("N", 1.0)) ** 0.1 * t
        return {"t": t, "shell_angle": np.sin(t) + wrong, "plate_angle": np.cos(t)}

    scene = load_scene(ACCURATE)
    with pytest.raises(SolveError, match=f"refining the mesh {MAX_REFINEMENTS} times, to N x {2 ** MAX_REFINEMENTS:g}, "
                                         r"M x 1, .*state the mesh's N and M to go finer"):
        choose_mesh(scene, 1e-3, execute(1e-3, {"N": 1.0, "M": 1.0}), execute)


@pytest.mark.parametrize("budget", [0.3, 0.6])
def test_the_step_takes_the_budget_the_mesh_leaves(budget):
    """Probes whose step error is exactly second order, 0.4 h^2 rad at most: Richardson estimates it
    exactly, and the step chosen leaves the error the budget allows."""
    t = np.linspace(0.0, 1.0, 201)

    def execute(h, candidate):
        return {"t": t, "shell_angle": np.sin(t) + 0.4 * h ** 2 * t, "plate_angle": np.cos(t)}

    scene = load_scene(ACCURATE)   # 1e-3 rad: the pilots at 0.05 s and 0.025 s straddle the steps allowed
    choice, estimates, step, is_result = choose_step(scene, 0.05, execute(0.05, False), execute, False, budget)
    assert not is_result and choice.value == step
    assert estimates[-1]["estimated_error"]["shell_angle"] == pytest.approx(0.4 * 0.025 ** 2, rel=1e-9)
    assert 0.4 * step ** 2 == pytest.approx(budget * 1e-3, rel=1e-9)   # the error at the step chosen


@pytest.mark.parametrize("below,steps", [(0.95, [0.025]), (0.85, [0.025, 0.0125])])
def test_a_step_just_below_the_pair_is_run_once_more_and_one_further_below_halves(below, steps):
    """The pilots keep their states (`run`): a step the pair allows is that pilot's own; one
    NEAR_PAIR below it is one more run; one further below, another halving."""
    t = np.linspace(0.0, 1.0, 201)
    ran = []

    def execute(h, candidate):
        ran.append(h)
        return {"t": t, "shell_angle": np.sin(t) + 0.4 * h ** 2 * t, "plate_angle": np.cos(t)}

    scene = load_scene(ACCURATE)
    budget = 0.25 * below ** 2   # the 0.025 s pilot's error is 0.25 of the tolerance
    choice, estimates, step, is_result = choose_step(scene, 0.05, execute(0.05, False), execute, True, budget)
    assert ran[1:] == steps
    if below >= NEAR_PAIR:
        assert not is_result and step == pytest.approx(0.025 * below)
    else:
        assert is_result and step == 0.0125


def test_a_pair_with_split_macro_steps_is_no_richardson_pair():
    """The coarse pilot's macro steps were split (an FMU discarded them): its difference from the
    finer one says nothing of the finer one's error, so the step is halved again although that
    difference is within the budget; the next pair, unsplit, decides."""
    t = np.linspace(0.0, 1.0, 201)
    ran = []

    def execute(h, candidate):
        ran.append(h)
        return {"t": t, "shell_angle": np.sin(t) + 0.4 * h ** 2 * t, "plate_angle": np.cos(t), SPLIT: 0}

    scene = load_scene(ACCURATE)
    coarse = {**execute(0.05, False), SPLIT: 12}
    choice, estimates, step, is_result = choose_step(scene, 0.05, coarse, execute, True, 0.6)
    assert ran[1:] == [0.025, 0.0125] and [e["split"] for e in estimates] == [True, False]
    assert is_result and step == 0.0125


def test_a_pilot_with_a_few_split_macro_steps_is_still_a_richardson_pilot():
    """One split macro step of 200 (the double pendulum's 1e-4 `cosim` pilot had its last sliver of a
    macro step split): the pair decides, as unsplit."""
    t = np.linspace(0.0, 1.0, 201)

    def execute(h, candidate):
        return {"t": t, "shell_angle": np.sin(t) + 0.4 * h ** 2 * t, "plate_angle": np.cos(t), SPLIT: 1}

    assert not split_too_often(execute(0.05, False)) and split_too_often({**execute(0.05, False), SPLIT: 3})
    scene = load_scene(ACCURATE)
    _, estimates, step, is_result = choose_step(scene, 0.05, execute(0.05, False), execute, True, 0.6)
    assert [e["split"] for e in estimates] == [False] and is_result and step == 0.025


def test_a_stated_mesh_leaves_the_step_its_fixed_share_less_the_modes(tmp_path):
    scene = load_scene(scene_file(tmp_path, stated_mesh))
    assert step_budget(scene, []) == pytest.approx(UNESTIMATED_MESH)
    assert step_budget(scene, [{"ratio": 0.1}]) == pytest.approx(UNESTIMATED_MESH - 0.1)


@pytest.mark.parametrize("edit,message", [
    (lambda s: s.replace('probes = ["shell_angle", "plate_angle"]', 'probes = ["shell_angel"]'),
     "'accuracy.probes' must name probes of the scene"),
    (lambda s: s.replace("tolerance = 1e-3", "tolerance = 1e-3\nrelative = 0.01"), "give exactly one of tolerance"),
    (lambda s: s.replace("tolerance = 1e-3", "tolerance = -1e-3"), "'accuracy.tolerance' must be > 0"),
])
def test_a_bad_accuracy_table_is_refused_naming_the_key(capsys, tmp_path, edit, message):
    code, out, err = run(capsys, "run", str(scene_file(tmp_path, edit)), "--out", str(tmp_path / "out"))
    assert code == 2 and message in err


def test_a_stiff_body_gets_the_rigid_suggestion_and_the_shell_does_not(capsys, tmp_path):
    stiff = scene_file(tmp_path, lambda s: s.replace("E = 210.0e9", "E = 210.0e12"))
    code, out, err = run(capsys, "run", str(stiff), "--end", "0.05", "--json", "--out", str(tmp_path / "stiff"))
    assert code == 0, err
    (suggestion,) = json.loads(out)["chosen"]["suggestions"]
    assert suggestion.startswith("body 'shell' could be rigid") and "shellbody: warning: body 'shell'" in err
    code, out, err = run(capsys, "run", str(scene_file(tmp_path)), "--end", "0.05", "--json",
                         "--out", str(tmp_path / "shell"))
    assert code == 0 and json.loads(out)["chosen"]["suggestions"] == []


def test_an_accuracy_probe_of_a_bodys_stress_keeps_it_flexible_and_silent(capsys, tmp_path):
    """The stiff shell of the test above, asked for its stress: it cannot be rigid, so no rigid run
    (whose series would lack the stress) and no suggestion."""
    stiff = scene_file(tmp_path, lambda s: stated_mesh(s).replace("E = 210.0e9", "E = 210.0e12")
                       .replace('probes = ["shell_angle", "plate_angle"]', 'probes = ["shell_angle", "shell_stress"]')
                       .replace("tolerance = 1e-3", "relative = 0.05"))
    code, out, err = run(capsys, "run", str(stiff), "--end", "0.05", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    assert json.loads(out)["chosen"]["suggestions"] == []


def test_a_relative_tolerance_on_a_strain_energy_chooses_the_four_bars_settings(capsys, tmp_path):
    code, out, err = run(capsys, "run", "four_bar_accuracy", "--end", "0.2", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    chosen = json.loads(out)["chosen"]
    settings = {c["setting"]: c["value"] for c in chosen["settings"]}
    assert settings["coupler.basis"] == "craig-bampton" and settings["coupler.modes"] >= 2 and settings["step"] > 0
    assert MODES in chosen["refinements"][0]["shares"]


def test_cosim_chooses_the_macro_step_the_same_way(capsys, tmp_path):
    """... and where its first (lean) step pilot meets the tolerance, runs once more at h*."""
    path = scene_file(tmp_path, stated_mesh)
    code, out, err = run(capsys, "cosim", str(path), "--end", "0.02", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    chosen = json.loads(out)["chosen"]
    settings = {c["setting"]: c["value"] for c in chosen["settings"]}
    assert settings["shell.basis"] == "craig-bampton" and settings["step"] < 0.02
    # Newton tightened with the request (1e-3 of its 1e-3 rad), so that pilots can tell its share apart
    assert settings["coupling_tolerance"] == pytest.approx(1e-6)
    assert chosen["pilots"][-1]["candidate"] is False
    assert settings["step"] == chosen["pilots"][-1]["predicted_step"] == chosen["runs"][-1]["step"]
    assert [r["pilot"] for r in chosen["runs"]] == [True] * (len(chosen["runs"]) - 1) + [False]
    pinned = (tmp_path / "out" / "cosim_chosen_scene.toml").read_text()   # the macro step as the scene's step
    assert tomllib.loads(pinned)["simulation"]["step"] == settings["step"]
    assert "# and, a command-line option: --coupling-tolerance 1e-06" in pinned


def test_a_cosim_step_pilot_predicted_to_be_the_result_records_everything_and_is(capsys, tmp_path):
    """At 3e-5 rad the first step pair misses the tolerance and predicts the next within it: that
    pilot records every probe and becomes the result (no second run)."""
    path = scene_file(tmp_path, lambda s: stated_mesh(s).replace("tolerance = 1e-3", "tolerance = 3e-5"))
    code, out, err = run(capsys, "cosim", str(path), "--end", "0.02", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    chosen = json.loads(out)["chosen"]
    step = next(c["value"] for c in chosen["settings"] if c["setting"] == "step")
    assert chosen["pilots"][-1]["candidate"] is True and len(chosen["pilots"]) >= 2
    assert step == chosen["pilots"][-1]["step"] == chosen["runs"][-1]["step"]
    assert [r["pilot"] for r in chosen["runs"]] == [True] * (len(chosen["runs"]) - 1) + [False]
    assert len(list((tmp_path / "out" / "pilots").glob("*timeseries.csv"))) == len(chosen["runs"]) - 1
    result = np.genfromtxt(tmp_path / "out" / "cosim_timeseries.csv", delimiter=",", names=True)
    assert result["t"][-1] == pytest.approx(0.02) and result["shell_stress"][-1] > 0   # the stress, which pilots lack
    assert (tmp_path / "out" / "cosim_timeseries.png").exists()


def test_cosim_measures_the_mesh_with_monolithic_pilots_and_chooses_what_run_chooses(capsys, tmp_path):
    """The mesh's share is a property of the bodies: `cosim` measures it with `run`'s pilots (the
    same choice as `run`), then its step with co-simulations on that mesh."""
    path = scene_file(tmp_path)   # the mesh left out
    chosen = {}
    for command in ("run", "cosim"):
        code, out, err = run(capsys, command, str(path), "--end", "0.02", "--json", "--out", str(tmp_path / command))
        assert code == 0, err
        chosen[command] = json.loads(out)["chosen"]
    mesh = {c: next(s["value"] for s in chosen[c]["settings"] if s["setting"] == "mesh") for c in chosen}
    assert mesh["cosim"] == mesh["run"]
    runs = chosen["cosim"]["runs"]
    doubled = [r for r in runs if r["mesh_scale"] and r["mesh_scale"] != runs[-1]["mesh_scale"]]
    assert doubled and all(r["monolithic"] for r in doubled)
    step_runs = [r for r in runs if not r["monolithic"]]   # the pilots on the chosen mesh, and the result
    assert len(step_runs) >= 2 and all(r["mesh_scale"] == runs[-1]["mesh_scale"] for r in step_runs)
    assert not any(r["monolithic"] for r in chosen["run"]["runs"])


def test_monolithic_mesh_pilots_only_where_run_can_run_the_scene():
    scene = load_scene(ACCURATE)
    assert monolithic_mesh_pilots(scene, 1.0) is not None
    assert monolithic_mesh_pilots(dataclasses.replace(scene, connections=[object()]), 1.0) is None
    assert monolithic_mesh_pilots(dataclasses.replace(scene, signal_fmus={"controller": object()}), 1.0) is None


def test_a_relative_tolerance_is_a_share_of_each_probes_peak(capsys, tmp_path):
    path = scene_file(tmp_path, lambda s: stated_mesh(s).replace("tolerance = 1e-3", "relative = 0.01"))
    code, out, err = run(capsys, "run", str(path), "--end", "0.05", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    last = json.loads(out)["chosen"]["pilots"][-1]
    # the error predicted at the chosen step (second order from the pilot's) within the step's share of 1% of each
    # angle's peak (the mesh is stated: its fixed share)
    assert last["ratio"] * (last["predicted_step"] / last["step"]) ** 2 <= UNESTIMATED_MESH * (1 + 1e-9)


def test_pilots_record_only_the_accuracy_probes_and_the_result_everything(capsys, tmp_path):
    path = scene_file(tmp_path, stated_mesh)
    code, out, err = run(capsys, "run", str(path), "--end", "0.02", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    chosen = json.loads(out)["chosen"]
    assert [r["pilot"] for r in chosen["runs"]] == [True] * (len(chosen["runs"]) - 1) + [False]
    assert chosen["runs"][-1]["step"] == next(c["value"] for c in chosen["settings"] if c["setting"] == "step")
    pilots = sorted((tmp_path / "out" / "pilots").glob("*timeseries.csv"))
    assert len(pilots) == len(chosen["runs"]) - 1
    head = pilots[0].read_text().splitlines()[0].split(",")
    assert "shell_angle" in head and "plate_angle" in head and "shell_stress" not in head
    assert "shell_stress" in (tmp_path / "out" / "timeseries.csv").read_text().splitlines()[0].split(",")


def test_the_order_of_three_meshes_is_kept_between_one_and_two():
    assert observed_order(None, {"a": 1e-3}) == {"a": 1.0}
    assert observed_order({"a": 4e-3, "b": 1e-3, "c": 1e-3}, {"a": 1e-3, "b": 1e-3, "c": 1e-5}) == \
        {"a": 2.0, "b": 1.0, "c": 2.0}
    assert observed_order({"a": 3e-3}, {"a": 1e-3})["a"] == pytest.approx(np.log2(3))


def test_a_density_scale_refines_only_what_a_scene_leaves_out(tmp_path):
    both = load_scene(ACCURATE, density_scale={"N": 4, "M": 2}).bodies["shell"].mesh   # the generator's N = M = 8
    assert both.n_elements == 2 * 32 * 16
    only_n = load_scene(scene_file(tmp_path, lambda s: s.replace('generator = "cylinder_sector"',
                                                                  'generator = "cylinder_sector"\nM = 10')),
                        density_scale={"N": 4, "M": 2}).bodies["shell"].mesh
    assert only_n.n_elements == 2 * 32 * 10
    stated = load_scene(scene_file(tmp_path, stated_mesh), density_scale={"N": 4, "M": 2}).bodies["shell"].mesh
    assert stated.n_elements == 2 * 39 * 10


def test_the_result_replays_the_finer_step_pilot_with_every_probe(capsys, tmp_path):
    """`run` does not integrate a second time: the result's states are the finer step pilot's, so its
    accuracy probes equal that pilot's to the last digit, and its other probes (the stress) equal a
    fresh integration at the same step."""
    path = scene_file(tmp_path, stated_mesh)
    code, out, err = run(capsys, "run", str(path), "--end", "0.02", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    summary = json.loads(out)
    chosen = summary["chosen"]
    assert summary["replayed"] is True   # and says so
    step = next(c["value"] for c in chosen["settings"] if c["setting"] == "step")
    assert step == chosen["pilots"][-1]["step"] == chosen["runs"][-2]["step"]
    result = np.genfromtxt(tmp_path / "out" / "timeseries.csv", delimiter=",", names=True)
    (name,) = (tmp_path / "out" / "pilots").glob(f"h{step:.4g}_*timeseries.csv")   # its label: the step, the scales
    pilot = np.genfromtxt(name, delimiter=",", names=True)
    for probe in ("t", "shell_angle", "plate_angle"):
        np.testing.assert_array_equal(result[probe], pilot[probe])
    scene = load_scene(path)
    modes = next(c["value"] for c in chosen["settings"] if c["setting"] == "shell.modes")
    fresh = [r.values["shell_stress"] for r in Transient(scene, end=0.02, step=step, modes=modes,
                                                           basis="craig-bampton").steps()]
    np.testing.assert_allclose(result["shell_stress"], fresh, rtol=1e-9)

"""Only what is asked: a run computes what its probes and snapshots need, nothing more."""
from shellbody.analysis.transient import Transient
from shellbody.assembly import ShellOperators
from shellbody.scene.loader import load_scene, shipped_scene

PENDULUM = shipped_scene("double_pendulum")


def test_a_run_builds_stress_operators_only_for_a_stress_probe_or_snapshot(tmp_path, monkeypatch):
    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    """Only what is asked: with the reduced body cached, a run without a von Mises probe or a
    snapshot never assembles the shell's strain operators; with one it does."""
    text = PENDULUM.read_text().replace("snapshots = [0.25, 0.5, 0.75, 1.0]", "snapshots = []")
    plain = tmp_path / "plain.toml"
    plain.write_text(text[:text.index("[probes.shell_stress]")] + text[text.index("[probes.kinetic]"):])
    stressed = tmp_path / "stressed.toml"
    stressed.write_text(text)
    list(Transient(load_scene(plain), end=0.002).steps())   # fills the cache
    built = []
    original = ShellOperators.build
    monkeypatch.setattr(ShellOperators, "build", lambda *a, **k: built.append(1) or original(*a, **k))
    list(Transient(load_scene(plain), end=0.002).steps())
    assert built == []
    list(Transient(load_scene(stressed), end=0.002).steps())
    assert built == [1]

"""The shell FMU in a non-Python FMI host: a small C program that loads the binary with dlopen.

The FMU's binary embeds Python, so the host needs libpython loadable and shellbody's packages
on PYTHONPATH (docs/fmu.md); the slave sets OPENBLAS_NUM_THREADS=1, without which FMI-NOTES.md
saw C hosts abort at exit.
"""
import os
import shutil
import site
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

import shellbody
from shellbody.fmu.builder import build_fmu
from shellbody.scene.loader import shipped_scene

HOST = Path(__file__).with_name("c_host") / "host.c"
LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")


@pytest.mark.skipif(shutil.which("gcc") is None or not LIBPYTHON.is_file(),
                    reason="needs gcc and a shared libpython")
def test_shell_fmu_runs_in_a_c_host(tmp_path, monkeypatch):
    import fmpy

    monkeypatch.setenv("SHELLBODY_CACHE", str(tmp_path / "cache"))
    fmu = build_fmu(shipped_scene("double_pendulum"), "shell", tmp_path / "shell.fmu")
    headers = Path(fmpy.__file__).parent / "c-code"
    host = tmp_path / "host"
    subprocess.run(["gcc", "-O1", f"-I{headers}", "-o", str(host), str(HOST), "-ldl"], check=True)
    unpacked = tmp_path / "fmu"
    zipfile.ZipFile(fmu).extractall(unpacked)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    binary = unpacked / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    paths = site.getsitepackages() + [str(Path(shellbody.__file__).resolve().parent.parent)]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONHOME"}
    env.update(LD_PRELOAD=str(LIBPYTHON), PYTHONPATH=os.pathsep.join(paths))
    proc = subprocess.run([str(host), str(binary), md.guid, (unpacked / "resources").as_uri(),
                           str(vr["hinge.Mz"]), str(vr["strain_energy"]), str(vr["damping_ratio"])],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr       # no crash, and a clean exit
    words = proc.stdout.split()
    assert words[0] == "strain_energy" and float(words[1]) > 0
    assert words[2:4] == ["bad_step_status", "2"]    # h = 0 answers fmi2Discard
    assert words[4:] == ["late_parameter_status", "3"]   # fmi2Error from the status guard
    assert "parameter 'damping_ratio' is fixed" in proc.stderr

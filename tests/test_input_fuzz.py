"""Bad input at random: every shipped scene with one key replaced by junk or deleted, and mesh files
corrupted byte by byte, must fail with a ShellbodyError that names the problem (or load), never
with another exception, a numpy overflow, or non-finite geometry.  Each kind of defect these found
is also tested by name in test_cli.py and test_mesh.py."""
import random
import tomllib
import warnings

import meshio
import numpy as np
import pytest
import tomli_w

from shellbody.errors import ShellbodyError
from shellbody.mesh.generators import rectangular_plate
from shellbody.mesh.io import read_mesh
from shellbody.mesh.trimesh import triangle_areas
from shellbody.mesh.validate import validate_mesh
from shellbody.scene.loader import load_scene, shipped_scene, shipped_scenes

JUNK = [-1, 0, 1e308, -1e-300, "x", "", [], [1], [1, 2, 3, 4], {"a": 1}, True, 10**30, [float("nan")], [[1, 2], [3]]]


def key_paths(data, prefix=()):
    """Every key and list index of a TOML document, depth first."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for k, v in items:
        yield prefix + (k,)
        yield from key_paths(v, prefix + (k,))


def mutated(data, rng: random.Random):
    """``data`` with one key replaced by junk, or deleted; and what was done."""
    path = rng.choice(list(key_paths(data)))
    parent = data
    for k in path[:-1]:
        parent = parent[k]
    if isinstance(parent, dict) and rng.random() < 0.2:
        del parent[path[-1]]
        return data, f"{path} deleted"
    parent[path[-1]] = junk = rng.choice(JUNK)
    return data, f"{path} = {junk!r}"


@pytest.mark.parametrize("seed", [1, 2])
def test_mutated_scenes_fail_only_with_scene_errors(tmp_path, seed):
    rng = random.Random(seed)
    names = sorted(shipped_scenes())
    for mesh_file in shipped_scene(names[0]).parent.glob("*.bdf"):   # the mesh files the scenes name
        (tmp_path / mesh_file.name).write_bytes(mesh_file.read_bytes())
    for _ in range(600):
        source = shipped_scene(rng.choice(names))
        data, what = mutated(tomllib.loads(source.read_text()), rng)
        path = tmp_path / source.name
        path.write_text(tomli_w.dumps(data))
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)   # an overflow is a defect too
            warnings.simplefilter("ignore", UserWarning)      # shellbody's own warnings are answers
            try:
                load_scene(path)
            except ShellbodyError:
                pass
            except Exception as exc:
                pytest.fail(f"{source.name}: {what}: {type(exc).__name__}: {exc}")


def corrupted(text: bytes, rng: random.Random) -> bytes:
    """``text`` truncated, with flipped bytes, a token replaced, or a line deleted or repeated."""
    lines = text.split(b"\n")
    kind = rng.choice(["truncate", "flip", "token", "delete", "repeat"])
    if kind == "truncate":
        return text[:rng.randrange(len(text))]
    if kind == "flip":
        data = bytearray(text)
        for _ in range(rng.randrange(1, 5)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        return bytes(data)
    k = rng.randrange(len(lines))
    if kind == "token":
        tokens = lines[k].split(b" ")
        tokens[rng.randrange(len(tokens))] = rng.choice([b"1e308", b"-1", b"0", b"nan", b"999", b"-5", b"1000000000"])
        lines[k] = b" ".join(tokens)
    elif kind == "delete":
        del lines[k]
    else:
        lines.insert(k, lines[k])
    return b"\n".join(lines)


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.filterwarnings("ignore::shellbody.errors.ShellbodyWarning")   # a corrupt card name is warned of
def test_corrupted_mesh_files_fail_only_with_mesh_errors(tmp_path, seed):
    rng = random.Random(seed)
    plate = rectangular_plate(N=4)
    originals = {}
    for name, fmt in (("plate22.msh", "gmsh22"), ("plate41.msh", "gmsh"), ("plate.inp", "abaqus"), ("plate.vtu", "vtu"),
                      ("plate.bdf", "nastran")):
        meshio.write_points_cells(tmp_path / name, plate.nodes, [("triangle", plate.triangles)], file_format=fmt,
                                  **({} if fmt in ("abaqus", "nastran") else {"binary": False}))   # a corrupt binary count: seconds in meshio
        originals[name] = (tmp_path / name).read_bytes()
    # the same plate as a placed instance of a part, with a reference point in the assembly
    originals["assembly.inp"] = (b"*Part, name=P\n" + originals["plate.inp"] + b"*End Part\n*Assembly, name=A\n"
                                 b"*Instance, name=P-1, part=P\n1., 2., 3.\n0., 0., 0., 0., 0., 1., 30.\n*End Instance\n"
                                 b"*Node\n1, 0., 0., 5.\n*Nset, nset=RP\n1\n*End Assembly\n")
    # a flat file's point mass on a reference node coupled to a node set
    originals["coupled.inp"] = originals["plate.inp"].replace(b"*ELEMENT", b"*Node\n1001, 0.5, 0.5, 0.2\n*ELEMENT", 1) + (
        b"*Nset, nset=RP\n1001\n*Nset, nset=PAD, generate\n1, 6, 1\n*Surface, type=NODE, name=S\nPAD, 1.\n*Coupling, "
        b"constraint name=C, ref node=RP, surface=S\n*Distributing\n*Element, type=MASS, elset=M\n9, 1001\n*Mass, "
        b"elset=M\n5.,\n")
    # Abaqus/CAE's point mass: on a reference point coupled to a node set of the instance
    originals["cae_mass.inp"] = originals["assembly.inp"].replace(b"*End Assembly\n", (
        b"*Nset, nset=PAD, instance=P-1\n1, 2, 3, 6\n*Surface, type=NODE, name=S\nPAD, 1.\n*Coupling, constraint "
        b"name=C, ref node=RP, surface=S\n*Distributing, weighting method=UNIFORM\n*Element, type=MASS, elset=M\n"
        b"9, 1\n*Mass, elset=M\n5.,\n*End Assembly\n"))
    # a nodal-thickness section, its material and nodal thicknesses; and a Nastran file with a
    # cylindrical system, corner thicknesses and a MAT1 material
    originals["sections.inp"] = originals["plate.inp"] + (
        b"*Shell Section, elset=ALL, material=STEEL, nodal thickness\n0.01, 5\n*Nodal Thickness\n1, 0.01\n2, 0.02\n"
        b"*Material, name=STEEL\n*Elastic\n2e11, 0.3\n*Density\n7850.\n")
    originals["tapered.bdf"] = shipped_scene("tapered_strip").with_suffix(".bdf").read_bytes()
    originals["masses.inp"] = originals["plate.inp"] + (
        b"*Element, type=MASS, elset=PM\n9001, 13\n*Element, type=ROTARYI, elset=PR\n9002, 13\n*Mass, elset=PM\n12.0,\n"
        b"*Rotary Inertia, elset=PR\n0.1, 0.2, 0.3, 0.01, 0., 0.\n*Elset, elset=PG, generate\n9001, 9002, 1\n")
    # point masses: a CONM2 on an RBE3 off the shell, one in a cylindrical system, one at a basic point
    originals["masses.bdf"] = originals["plate.bdf"].replace(b"ENDDATA", b"GRID,900,,0.5,0.5,0.\nRBE3,7,,900,123,1.0,"
                                                             b"123,1,2\n,3,4\nCONM2,5,900,,2.0,0.,0.,0.1\n,0.1,,0.1,,,0.1\n"
                                                             b"CORD2C,3,0,0.,0.,0.,0.,0.,1.\n,1.,0.,0.\nCONM2,6,7,3,1.0\n"
                                                             b"CONM2,8,9,-1,1.0,0.,0.,0.\nENDDATA")
    for _ in range(1500):
        name = rng.choice(sorted(originals))
        path = tmp_path / f"corrupt_{name}"
        path.write_bytes(corrupted(originals[name], rng))
        try:
            mesh = read_mesh(path)
            validate_mesh(mesh)
        except ShellbodyError:
            continue
        except Exception as exc:
            pytest.fail(f"{name}: {type(exc).__name__}: {exc}")
        assert np.isfinite(mesh.nodes).all() and np.isfinite(triangle_areas(mesh.nodes, mesh.triangles)).all()

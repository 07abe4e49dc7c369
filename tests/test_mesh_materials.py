"""material = "mesh": a shell's material from its mesh file (Abaqus *Shell Section material= and
*Material; Nastran PSHELL MID1 and MAT1), the same numbers as the scene's own material."""
import numpy as np
import pytest

from shellbody.analysis.static import solve_static
from shellbody.errors import SceneError, ShellbodyWarning
from shellbody.material import MaterialMap
from shellbody.scene.loader import load_scene
from test_thickness import SECTIONS, scene, scene_text, stepped_inp

STEEL = "*Material, name=Steel\n*Elastic\n2.0e11, 0.0\n*Density\n7850.\n"
ALU = "*Material, name=Alu\n*Elastic\n7.0e10, 0.33\n*Density\n2700.\n"
STEEL_AND_ALU = SECTIONS.replace("elset=TIP, material=STEEL", "elset=TIP, material=ALU") + STEEL + ALU


def from_mesh(tmp_path, sections: str):
    """The stepped strip from its Abaqus file with ``sections``, material and thickness from the file,
    and no [materials] table."""
    path = stepped_inp(tmp_path, sections)
    text = path.read_text()
    start = text.index("[materials.steel]")
    text = text[:start] + text[text.index("[bodies.strip]"):]
    path.write_text(text.replace('material = "steel"', 'material = "mesh"'))
    return path


def test_material_mesh_takes_the_abaqus_material_of_the_shell_sections(tmp_path):
    body = load_scene(from_mesh(tmp_path, SECTIONS + STEEL)).bodies["strip"]
    material = body.section.material
    assert (material.E, material.nu, material.rho, material.name) == (2.0e11, 0.0, 7850.0, "Steel")
    assert solve_static(load_scene(from_mesh(tmp_path, SECTIONS + STEEL))).probes["tip"] == \
        solve_static(scene(tmp_path)).probes["tip"]


def test_material_mesh_takes_the_nastran_mat1_of_the_pshell_cards(tmp_path):
    mesh = scene(tmp_path).bodies["strip"].mesh
    lines = ["BEGIN BULK", "PSHELL,1,1,.02,1", "PSHELL,2,1,.01,1", "MAT1,1,2.0e11,,0.,7850."]
    lines += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(mesh.nodes.tolist())]
    root = mesh.nodes[mesh.triangles][:, :, 0].max(axis=1) <= 1.0 + 1e-9
    lines += [f"CTRIA3,{e + 1},{1 if r else 2},{a + 1},{b + 1},{c + 1}"
              for e, ((a, b, c), r) in enumerate(zip(mesh.triangles.tolist(), root))]
    (tmp_path / "strip.bdf").write_text("\n".join(lines + ["ENDDATA"]) + "\n")
    path = from_mesh(tmp_path, "")
    path.write_text(path.read_text().replace('file = "strip.inp"', 'file = "strip.bdf"'))
    body = load_scene(path).bodies["strip"]
    assert (body.section.material.E, body.section.material.rho, body.section.material.name) == (2e11, 7850.0, "MAT1 1")
    assert solve_static(load_scene(path)).probes["tip"] == solve_static(scene(tmp_path)).probes["tip"]


def test_material_mesh_takes_a_material_per_section_as_a_scene_table_gives_them(tmp_path):
    """Steel on the root's section, aluminium on the tip's: each element its section's material, and
    the numbers of the scene's [bodies.strip.material] table of the same two."""
    body = load_scene(from_mesh(tmp_path, STEEL_AND_ALU)).bodies["strip"]
    material = body.section.material
    assert isinstance(material, MaterialMap) and [m.name for m in material.materials] == ["Steel", "Alu"]
    root = body.mesh.nodes[body.mesh.triangles][:, :, 0].max(axis=1) <= 1.0 + 1e-9
    assert np.array_equal(material.E, np.where(root, 2e11, 7e10))
    assert np.array_equal(material.nu, np.where(root, 0.0, 0.33))
    text = scene_text().replace('material = "steel"\n', "").replace(
        "[bodies.strip]", "[materials.alu]\nE = 7.0e10\nnu = 0.33\nrho = 2700.0\n\n[bodies.strip]").replace(
        "[bodies.strip.thickness]",
        '[bodies.strip.material]\ndefault = "alu"\nroot = "steel"\n\n[bodies.strip.thickness]')
    (tmp_path / "table.toml").write_text(text)
    assert solve_static(load_scene(tmp_path / "table.toml")).probes["tip"] == \
        pytest.approx(solve_static(load_scene(from_mesh(tmp_path, STEEL_AND_ALU))).probes["tip"], rel=1e-12)


@pytest.mark.parametrize("sections,match", [
    (SECTIONS, r"is \"mesh\", but the material STEEL of element set 'ROOT' is a material the file does not define"),
    (SECTIONS + STEEL.replace("*Elastic", "*Elastic, type=ENGINEERING CONSTANTS"),
     r"the material Steel of element set 'ROOT' is elastic of type engineering constants, not isotropic"),
    (SECTIONS + STEEL.replace("2.0e11, 0.0\n", "2.0e11, 0.0, 20.\n2.1e11, 0.0, 100.\n"),
     r"is given at several temperatures"),
    (SECTIONS + STEEL.replace("2.0e11, 0.0", "2.0e11, 0.6"), r"has E = 2e\+11, nu = 0.6 and rho = 7850"),
    (SECTIONS.replace(", material=STEEL", "") + STEEL,
     r"the material of element set 'ROOT' is not given: its \*Shell Section has no material="),
])
def test_mesh_materials_shellbody_cannot_use_are_refused(tmp_path, sections, match):
    with pytest.raises(SceneError, match=match):
        load_scene(from_mesh(tmp_path, sections))


def test_material_mesh_needs_a_file_that_gives_one(tmp_path):
    path = from_mesh(tmp_path, "")
    path.write_text(path.read_text().replace('thickness = "mesh"', "thickness = 0.01"))
    with pytest.raises(SceneError, match=r"is \"mesh\", but mesh 'strip.inp' gives no material \(Abaqus"):
        load_scene(path)


def test_a_scene_material_other_than_the_files_is_warned_of(tmp_path):
    """The file names aluminium for the tip; the scene gives the whole shell its steel."""
    alu = STEEL_AND_ALU
    with pytest.warns(ShellbodyWarning, match=r"'bodies.strip.material' gives the whole shell 'steel' \(E = 2e\+11, "
                                              r"nu = 0, rho = 7850\), but mesh 'strip.inp' names Alu for some"):
        load_scene(stepped_inp(tmp_path, alu))

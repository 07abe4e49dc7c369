"""Nastran bulk data read the way Nastran reads it: meshio alone placed grids given in local
coordinate systems at their local coordinates, dropped INCLUDE files, large-field and lower-case
cards in silence, and stopped at fields after an element's grids."""
import logging

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from shellbody.errors import MeshError, ShellbodyWarning
from shellbody.mesh import generators
from shellbody.mesh.io import read_mesh

NASTRAN_PLATES = """BEGIN BULK
$ a free-field PSHELL, a small-field one with Nastran's exponent without E, and a large-field one (MID2 = 1)
PSHELL,1,1,.01,1
PSHELL         2       1    2.-2       1
PSHELL*                3               1            0.03               1
GRID          11              0.      0.      0.
GRID          12              1.      0.      0.
GRID          13              1.      1.      0.
GRID          14              0.      1.      0.
GRID          15              2.      0.      0.
GRID          16              2.      1.      0.
CTRIA3       101       1      11      12      13
CTRIA3       102       1      11      13      14
CQUAD4       103       2      12      15      16      13
ENDDATA
"""


def test_a_nastran_file_keeps_its_ids_its_properties_and_their_thicknesses(tmp_path):
    path = tmp_path / "plates.bdf"
    path.write_text(NASTRAN_PLATES)
    mesh = read_mesh(path)
    assert mesh.node_name(0) == "node 11" and mesh.element_name(4) == "element 103"   # before: 0-based indices
    assert mesh.element_sets["property_1"].tolist() == [0, 1] and len(mesh.element_sets["property_2"]) == 4
    assert mesh.shell_sections == {"property_1": 0.01, "property_2": 0.02, "property_3": 0.03}


def test_nastran_shell_cards_with_fields_after_their_grids_are_read(tmp_path):
    """meshio reads every field after an element's grids as another grid: before, a CTRIA3 with its
    THETA stopped the read ("invalid literal for int() ... '0.0'"), and large-field CTRIA3* cards
    were skipped unread."""
    cards = ("CTRIA3       101       1      11      12      13     0.0     0.0\n"
             "+                        .01     .01     .01\n"              # corner thicknesses
             "CTRIA3,102,1,11,13,14,30.\n"                                 # free field, THETA = 30
             "CTRIA3*              103               1              12              15\n"
             "*                     16\n")                                 # large field
    text = NASTRAN_PLATES.split("CTRIA3")[0] + cards + "ENDDATA\n"
    path = tmp_path / "fields.bdf"
    path.write_text(text)
    mesh = read_mesh(path)
    assert [mesh.element_name(e) for e in range(3)] == ["element 101", "element 102", "element 103"]
    assert mesh.node_list(mesh.triangles[2]) == [12, 15, 16]


def _local(kind: str, x: np.ndarray) -> np.ndarray:
    """Rectangular coordinates as the system kind's (R, theta, z) or (R, theta, phi), in degrees."""
    if kind == "R":
        return x
    r_xy, r = np.hypot(x[:, 0], x[:, 1]), np.linalg.norm(x, axis=1)
    phi = np.degrees(np.arctan2(x[:, 1], x[:, 0]))
    if kind == "C":
        return np.column_stack([r_xy, phi, x[:, 2]])
    return np.column_stack([r, np.degrees(np.arccos(x[:, 2] / r)), phi])


def _free(name: str, *fields) -> str:
    """A free-field card, eight data fields a line."""
    text = [repr(f) if isinstance(f, float) else str(f) for f in fields]
    lines = [",".join([name if k == 0 else "+", *text[k:k + 8]]) for k in range(0, len(text), 8)]
    return "\n".join(lines)


def test_grids_in_chained_local_systems_are_placed_in_the_basic_system(tmp_path):
    """Rectangular, cylindrical and spherical CORD2 systems, each given in the one before (the
    spherical one's points in cylindrical coordinates), a CORD1R through three grids of the
    cylindrical system, and GRDSET's default CP: every grid lands where the mesh has it, to round-off."""
    mesh = generators.cylinder_sector(2.0, 3.0, N=6)
    origins = {1: np.array([0.5, -1.0, 2.0]), 2: np.array([-3.0, 1.0, 0.5]), 3: np.array([1.0, 2.0, -1.0])}
    axes = {c: Rotation.from_euler("zyx", angles, degrees=True).as_matrix()
            for c, angles in {1: [30, 20, 10], 2: [-70, 45, 100], 3: [150, -30, 60]}.items()}
    kinds, reference = {1: "R", 2: "C", 3: "S"}, {1: 0, 2: 1, 3: 2}

    def coordinates(cid: int, x: np.ndarray) -> np.ndarray:   # basic points in system cid's coordinates
        return np.atleast_2d(x) if cid == 0 else _local(kinds[cid], (np.atleast_2d(x) - origins[cid]) @ axes[cid])

    cards = ["BEGIN BULK", "GRDSET,,2"]
    for cid in (1, 2, 3):
        a, b, c = origins[cid], origins[cid] + 2.0 * axes[cid][:, 2], origins[cid] + axes[cid][:, 0] + axes[cid][:, 2]
        cards.append(_free(f"CORD2{kinds[cid]}", cid, reference[cid],
                           *coordinates(reference[cid], np.array([a, b, c])).ravel().tolist()))
    # system 4 through grids 1, 2 and 9: origin grid 1, z towards grid 2, x in the plane of grid 9
    g = mesh.nodes[[0, 1, 8]]
    z = (g[1] - g[0]) / np.linalg.norm(g[1] - g[0])
    y = np.cross(z, g[2] - g[0])
    y /= np.linalg.norm(y)
    origins[4], axes[4], kinds[4] = g[0], np.column_stack([np.cross(y, z), y, z]), "R"
    cards.append(_free("CORD1R", 4, 1, 2, 9))
    systems = [(0, 1, 2, 3, 4, None)[i % 6] for i in range(len(mesh.nodes))]
    systems[0] = systems[1] = systems[8] = None   # the grids of system 4 in GRDSET's system 2
    for i, (x, cp) in enumerate(zip(mesh.nodes, systems)):
        cards.append(_free("GRID", i + 1, "" if cp is None else cp, *coordinates(2 if cp is None else cp, x)[0].tolist()))
    cards += [f"CTRIA3,{e + 1},1,{a + 1},{b + 1},{c + 1}" for e, (a, b, c) in enumerate(mesh.triangles.tolist())]
    path = tmp_path / "local.bdf"
    path.write_text("\n".join(cards + ["ENDDATA"]) + "\n")
    read = read_mesh(path)
    assert set(systems) == {0, 1, 2, 3, 4, None}
    np.testing.assert_allclose(read.nodes, mesh.nodes, rtol=0, atol=1e-13)
    assert read.triangles.tolist() == mesh.triangles.tolist()


def test_systems_and_grids_in_small_and_large_field(tmp_path):
    """A large-field CORD2C over three lines and small-field grids in it: the cylindrical system
    of origin (1, 0, 0) and axis along basic y, x along basic z, puts (R, theta, z) = (2, 90, 3)
    at basic (1, 3, 0) + 2 y_local, y_local = z x x = (1, 0, 0): basic (3, 3, 0)."""
    cord = ("CORD2C*                5               0              1.              0.\n"
            "*                     0.              1.              1.              0.\n"
            "*                     1.              0.              1.\n")
    grids = "".join(f"GRID    {i:>8}{5:>8}{r:>8}{t:>8}{z:>8}\n" for i, (r, t, z) in
                    enumerate([("2.", "90.", "3."), ("2.", "0.", "3."), ("2.", "90.", "4.")], start=1))
    path = tmp_path / "fixed.bdf"
    path.write_text("BEGIN BULK\n" + cord + grids + "CTRIA3         1       1       1       2       3\nENDDATA\n")
    np.testing.assert_allclose(read_mesh(path).nodes, [[3, 3, 0], [1, 3, 2], [3, 4, 0]], atol=1e-15)


def test_include_files_bulk_data_alone_lower_case_and_drilling_shell_cards_are_read(tmp_path, caplog):
    """A deck with executive and case control that INCLUDEs a file of bulk data alone, lower-case
    cards, and CQUADR and CTRIAR elements with THETA: the mesh of the plain plates' file.  Before,
    the INCLUDE's elements were lost, and the other files stopped the read."""
    flat = tmp_path / "plates.bdf"
    flat.write_text(NASTRAN_PLATES)
    bulk = [line for line in NASTRAN_PLATES.splitlines()[1:-1]]
    grids = [line for line in bulk if line.startswith("GRID")]
    (tmp_path / "grids.bdf").write_text("\n".join(line.lower() for line in grids) + "\n")   # no BEGIN BULK
    rest = [line for line in bulk if not line.startswith("GRID")]
    rest = [line.replace("CTRIA3  ", "CTRIAR  ").replace("CQUAD4  ", "CQUADR  ") + ("     30." if line[0] == "C" else "")
            for line in rest]
    deck = tmp_path / "deck.dat.bdf"
    deck.write_text("SOL 101\nCEND\nSUBCASE 1\n  LOAD = 1\nBEGIN BULK\nINCLUDE 'grid\n  s.bdf'\n" + "\n".join(rest)
                    + "\nMAT1,1,2.1e11,,.3\nFORCE,1,13,,1.,0.,0.,1.\nSPC1,1,123456,11,14\nENDDATA\n")
    with caplog.at_level(logging.INFO, logger="shellbody.mesh.nastran_input"):
        read = read_mesh(deck)
    expected = read_mesh(flat)
    np.testing.assert_array_equal(read.nodes, expected.nodes)
    assert read.triangles.tolist() == expected.triangles.tolist()
    assert read.shell_sections == expected.shell_sections
    assert read.element_name(4) == "element 103"
    assert "cards not read (a mesh takes grids, shell elements, PSHELL thicknesses, MAT1 materials and coordinate " \
           "systems): FORCE x1, SPC1 x1" in caplog.text
    alone = tmp_path / "alone.bdf"
    alone.write_text(NASTRAN_PLATES.replace("BEGIN BULK\n", "").replace("ENDDATA\n", ""))
    np.testing.assert_array_equal(read_mesh(alone).nodes, expected.nodes)


def _plates(tmp_path, replace: dict[str, str], add: str = "") -> str:
    text = NASTRAN_PLATES
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "plates.bdf"
    path.write_text(text.replace("ENDDATA", add + "ENDDATA"))
    return path


GRID_11 = "GRID          11              0.      0.      0."


@pytest.mark.parametrize("replace,add,match", [
    ({GRID_11: "GRID          11       5      0.      0.      0."}, "",
     r"GRID 11 is given in coordinate system 5, which no CORD1R/C/S or CORD2R/C/S card of the file defines"),
    ({GRID_11: "GRID          11       7      0.      0.      0."}, "CORD1R,7,11,12,13\n",
     r"coordinate system 7 is defined through itself \(system 7 -> GRID 11 -> system 7\)"),
    ({GRID_11: "GRID          11       7      0.      0.      0."}, "CORD2R,7,0,0.,0.,0.,0.,0.,1.\n,0.,0.,2.\n",
     r"CORD2R card at .* line 15: coordinate system 7's points A, B and C lie on one line"),
    ({GRID_11: "GRID          11       7      0.      0.      0."},
     "CORD2R,7,0,0.,0.,0.,0.,0.,1.\n,1.,0.,0.\nCORD2C,7,0,0.,0.,0.,0.,0.,1.\n,1.,0.,0.\n",
     r"CORD2C card at .* line 17: coordinate system 7 is also defined at .* line 15"),
    ({}, "GRID,12,,5.,5.,5.\n", r"GRID 12 is defined twice, at .* line 7 and at .* line 15"),
    ({GRID_11: "GRID,11,,1.e999,0.,0."}, "", r"GRID card at .* line 6: field 4 is '1.e999', not a finite number of magnitude at most 1e\+50"),
    ({"CTRIA3       102       1      11      13      14": "CTRIA3       102       1      11      13      99"}, "",
     r"CTRIA3 element 102 at .* line 13 uses GRID 99, which the file does not have"),
    ({}, "CSHEAR,104,2,12,15,16,13\n", r"CSHEAR element 104 at .* line 15 is no linear shell element"),
    ({"CTRIA3       101       1      11      12      13": "CTRIA3       101       1      11      12      13"
                                                          "      0.    .005"}, "",
     r"CTRIA3 element 101 at .* line 12 has the offset ZOFFS = .005 of its reference plane"),
    ({}, "INCLUDE 'missing.bdf'\n", r"the INCLUDE file '.*missing.bdf' at .* line 15 does not exist"),
    ({"CTRIA3       101": "CTRIA3       1x1"}, "", r"CTRIA3 card at .* line 12: field 2 is '1x1', not an integer"),
])
def test_bulk_data_that_would_be_read_wrong_is_refused_naming_the_card(tmp_path, replace, add, match):
    with pytest.raises(MeshError, match=match):
        read_mesh(_plates(tmp_path, replace, add))


def _second_line(fields: dict[int, str]) -> str:
    """A small-field continuation line with ``fields`` {field number 2..9: text}."""
    return "+       " + "".join(f"{fields.get(k, ''):>8}" for k in range(2, 10))


@pytest.mark.parametrize("corners,expected", [
    (_second_line({4: ".01", 5: ".02", 6: ".03"}), [0.01, 0.02, 0.03]),   # TFLAG (field 3) blank: thicknesses
    (_second_line({3: "1", 4: "1.", 6: "2."}), [0.01, 0.01, 0.02]),   # TFLAG 1: fractions of T; blank: T
    (_second_line({3: "0", 6: ".03"}), [0.01, 0.01, 0.03]),
])
def test_corner_thicknesses_are_read_for_their_element(tmp_path, corners, expected):
    """Before, corner thicknesses were cut away unread, so a tapered element took its property's T."""
    path = _plates(tmp_path, {"CTRIA3       101       1      11      12      13":
                              "CTRIA3       101       1      11      12      13\n" + corners})
    mesh = read_mesh(path)
    assert mesh.shell_sections["property_1"] == 0.01
    np.testing.assert_allclose(mesh.corner_thickness[0], expected, rtol=1e-15)
    assert np.isnan(mesh.corner_thickness[1:]).all()   # the others give none


def test_a_quads_corner_thicknesses_go_to_its_four_triangles(tmp_path):
    """A thickness linear over the quad, t = 0.01 + 0.002 x + 0.004 y at its corners (1, 0), (2, 0),
    (2, 1), (1, 1): each triangle has it at its corners (the centre's the mean), and their mean is
    t at its centroid."""
    t = lambda x, y: 0.01 + 0.002 * x + 0.004 * y
    corners = [t(1, 0), t(2, 0), t(2, 1), t(1, 1)]
    line = _second_line({4 + k: f"{c:.4f}" for k, c in enumerate(corners)})
    path = _plates(tmp_path, {"CQUAD4       103       2      12      15      16      13":
                              "CQUAD4       103       2      12      15      16      13\n" + line})
    mesh = read_mesh(path)
    at = mesh.nodes[mesh.triangles[2:]]
    np.testing.assert_allclose(mesh.corner_thickness[2:], t(at[:, :, 0], at[:, :, 1]), rtol=1e-14)
    centroids = at.mean(axis=1)
    np.testing.assert_allclose(mesh.corner_thickness[2:].mean(axis=1), t(centroids[:, 0], centroids[:, 1]),
                               rtol=1e-14)


def test_a_corner_thickness_that_is_not_positive_is_refused(tmp_path):
    path = _plates(tmp_path, {"CTRIA3       101       1      11      12      13":
                              "CTRIA3       101       1      11      12      13\n"
                              + _second_line({4: ".01", 5: "-.01", 6: ".01"})})
    with pytest.raises(MeshError, match=r"CTRIA3 element 101 at .* line 12 has corner thicknesses \[0.01, -0.01, "
                                        r"0.01\] \(TFLAG 0, its PSHELL's T 0.01\): each must be > 0"):
        read_mesh(path)


def test_cards_that_carry_stiffness_or_mass_left_out_are_warned_of(tmp_path):
    """Beams are structure the shell's mesh leaves out; before, they were dropped in silence
    (materials and loads are logged only).  A CONM2 is read, a point mass, and an RBE2 a connector."""
    path = _plates(tmp_path, {}, "CBAR,201,9,11,12,0.,0.,1.\nCONM2,301,13,,5.\nRBE2,401,11,123456,14\nMAT1,1,2e11,,.3\n")
    with pytest.warns(ShellbodyWarning, match=r"CBAR x1 carry stiffness or mass that the shell's mesh leaves out"):
        mesh = read_mesh(path)
    assert mesh.n_elements == 6
    assert [(m.name, mesh.node_list(m.nodes), m.mass) for m in mesh.point_masses] == [("CONM2 301", [13], 5.0)]
    tie = mesh.connectors["RBE2 401"]
    assert (mesh.node_list(tie.nodes), tie.point.tolist(), tie.kind) == ([14], [0.0, 0.0, 0.0], "rigid")


def test_pshell_cards_that_nastran_models_otherwise_are_warned_of(tmp_path):
    """A PSHELL without MID2 is a membrane in Nastran; 12I/T^3, TS/T and MID4 change its bending,
    shear and coupling; shellbody's shell has none of these.  Its NSM is read."""
    path = _plates(tmp_path, {"PSHELL,1,1,.01,1": "PSHELL,1,1,.01,,,,,2.5", "PSHELL         2       1    2.-2       1":
                              "PSHELL         2       1    2.-2       1      .5       1      .7"})
    with pytest.warns(ShellbodyWarning) as caught:
        mesh = read_mesh(path)
    assert mesh.shell_sections["property_1"] == 0.01 and mesh.section_nonstructural == {"property_1": 2.5}
    message = str(caught[0].message)
    assert "PSHELL 1 (" in message and "has no MID2, which makes it a membrane in Nastran" in message
    assert "NSM" not in message   # read: nonstructural_mass = "mesh" takes it
    assert "PSHELL 2 (" in message and "scales its bending stiffness by 12I/T^3 = 0.5, has the shear ratio TS/T = 0.7" \
        in message and "PSHELL 3" not in message
    composite = _plates(tmp_path, {}, "PCOMP,4,,,,,,,\n,1,.002,0.\n")
    assert np.isnan(read_mesh(composite).shell_sections["property_4"])


@pytest.mark.parametrize("mat1,expected", [
    ("MAT1,1,2.1e11,,.3,7850.", (2.1e11, 0.3, 7850.0)),
    ("MAT1,1,2.6e11,1e11", (2.6e11, 0.3, 0.0)),                  # E and G: NU = E / (2 G) - 1; RHO blank is 0
    ("MAT1,1,,1e11,.3,2700.", (2.6e11, 0.3, 2700.0)),            # G and NU: E = 2 (1 + NU) G
    ("MAT1,1,2.1e11", "gives only one of E, G and NU"),
    ("MAT1,1,2.1e11,1e11,.3", "which do not agree as an isotropic material's"),
    ("MAT8,1,1.4e11,1e10,.3", "is no isotropic MAT1 material"),
    ("", "is a material the file does not define"),
])
def test_the_material_of_each_property_is_its_mid1s_mat1(tmp_path, mat1, expected):
    found = read_mesh(_plates(tmp_path, {}, mat1 + "\n" if mat1 else "")).section_materials["property_1"]
    if isinstance(expected, str):
        assert expected in found.unusable
    else:
        assert not found.unusable and found.name == "MAT1 1"
        np.testing.assert_allclose((found.E, found.nu, found.rho), expected, rtol=1e-14)

"""Every error of the file reader, with its whole one-line message (``vnlkit._io``).

The rule (README, docs/conventions.md): a bad file gives one line naming the file, the field and the
index.  test_io.py checks pieces of the messages for a corpus of bad files; a mutation audit found that
pieces let a wrong field path (``base`` for ``segments[0]``, ``.colour`` for ``colour``) or a skipped
check (a negative value caught later under another name) pass.  Here every message is compared whole;
each expected message is the field path of the bad value (as written in the file) and what is wrong
with it.  Also: the values at the edge of each check that must be accepted (0 g, disk 0, count 1).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vnlkit
from vnlkit import _io

from test_units import COMPACT, EXPLICIT

E = EXPLICIT.split("\n[loads]")[0] + "\n"  # the explicit form without its loads
C = COMPACT


def rep(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


CASES = [
    ('joint count',
     rep(E,"[[joints]]\norientation_deg = 30.0\ncurve_radius_mm = 6.5\n",""),
     'joints: 3 [[disks]] need 2 [[joints]], got 1'),
    ('disk radius neg',
     rep(E,"radius_mm = 4.75","radius_mm = -1.0"),
     'disks[1].radius_mm: must be positive, got -1'),
    ('disk radius zero',
     rep(E,"radius_mm = 4.75","radius_mm = 0"),
     'disks[1].radius_mm: must be positive, got 0'),
    ('mass neg',
     rep(E,"mass_g = 0.5","mass_g = -2.5"),
     'disks[1].mass_g: must be >= 0, got -2.5'),
    ('mass missing',
     rep(E,"mass_g = 0.5\n",""),
     'disks[1]: missing key `mass_g` (give it for every disk or for none)'),
    ('joint unknown',
     rep(E,"curve_radius_mm = 7.25","curve_radius_mm = 7.25\ncolour = 1"),
     'joints[1].colour: unknown key (allowed: curve_radius_mm, lower_face, orientation_deg, upper_face)'),
    ('joint both missing',
     rep(E,"orientation_deg = -120.0\ncurve_radius_mm = 7.25\n","colour = 1\n").replace("colour = 1\n",""),
     'joints[1]: missing key `curve_radius_mm` (or `lower_face` and `upper_face`)'),
    ('orientation type',
     rep(E,"orientation_deg = -120.0",'orientation_deg = "x"'),
     "joints[1].orientation_deg: expected a number, got 'x'"),
    ('tendon unknown',
     rep(E,"end_disk = 1","end_disk = 1\nspool = 2"),
     'tendons[1].spool: unknown key (allowed: angle_deg, end_disk, friction, offset_mm, pretension_N, stiffness_N_per_mm)'),
    ('tendon end+offset missing',
     rep(E,"offset_mm = 2.5\nend_disk = 1\n",""),
     'tendons[1]: missing key `end_disk`'),
    ('angle type',
     rep(E,"angle_deg = 250.0","angle_deg = true"),
     'tendons[1].angle_deg: expected a number, got True'),
    ('offset zero',
     rep(E,"offset_mm = 2.5","offset_mm = 0.0"),
     'tendons[1].offset_mm: must be positive, got 0'),
    ('end disk last',
     rep(E,"offset_mm = 3.0\nend_disk = 2","offset_mm = 3.0\nend_disk = 5"),
     'tendons[2].end_disk: must be a disk in 1..2, got 5'),
    ('density neg',
     "density_kg_m3 = -5.0\n"+E.replace("mass_g = 1.25\n","").replace("mass_g = 0.5\n","").replace("mass_g = 0.75\n",""),
     'density_kg_m3: must be positive, got -5'),
    ('top unknown',
     "colour = 3\n"+E,
     'colour: unknown key (allowed: base, density_kg_m3, disks, joints, loads, name, segments, tendons)'),
    ('disks not tables',
     E.replace("[[disks]]\nlength_mm = 11.0\nradius_mm = 5.5\nmass_g = 1.25\n","",1).replace("name = \"units\"","name = \"units\"\ndisks = [1, 2]").split("[[disks]]")[0] + "[[joints]]" + E.split("[[joints]]",1)[1],
     'disks: expected at least one [[disks]] table'),
    ('disks int',
     'disks = 3\n[[joints]]\norientation_deg = 0.0\ncurve_radius_mm = 6.0\n',
     'disks: expected at least one [[disks]] table'),
    ('base not table',
     "base = 3\n[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\n",
     'base: expected a table, got int'),
    ('base unknown',
     rep(C,"mass_g = 2.5","mass_g = 2.5\ncolour = 1"),
     'base.colour: unknown key (allowed: length_mm, mass_g, radius_mm)'),
    ('base length neg',
     rep(C,"length_mm = 7.5","length_mm = -7.5"),
     'base.length_mm: must be positive, got -7.5'),
    ('base radius zero',
     rep(C,"radius_mm = 5.25","radius_mm = 0.0"),
     'base.radius_mm: must be positive, got 0'),
    ('base mass neg',
     rep(C,"mass_g = 2.5","mass_g = -2.5"),
     'base.mass_g: must be >= 0, got -2.5'),
    ('seg length neg',
     rep(C,"disk_length_mm = 10.5","disk_length_mm = -1.0"),
     'segments[0].disk_length_mm: must be positive, got -1'),
    ('seg radius neg',
     rep(C,"disk_radius_mm = 4.75","disk_radius_mm = -1.0"),
     'segments[0].disk_radius_mm: must be positive, got -1'),
    ('seg curve zero',
     rep(C,"curve_radius_mm = 6.25","curve_radius_mm = 0.0"),
     'segments[0].curve_radius_mm: must be positive, got 0'),
    ('seg mass neg',
     rep(C,"disk_mass_g = 0.625","disk_mass_g = -0.5"),
     'segments[0].disk_mass_g: must be >= 0, got -0.5'),
    ('sets not list',
     "[[segments]]\njoints = 2\ntendon_sets = 3\n",
     'segments[0].tendon_sets: expected [[segments.tendon_sets]] tables'),
    ('set offset neg',
     rep(C,"offset_mm = 2.75","offset_mm = -2.75"),
     'segments[0].tendon_sets[0].offset_mm: must be positive, got -2.75'),
    ('set both',
     rep(C,"angles_deg = [70.0]","angles_deg = [70.0]\nfirst_angle_deg = 5.0"),
     'segments[0].tendon_sets[1]: give either `angles_deg` or `count` and `first_angle_deg`, not both'),
    ('set angles type',
     rep(C,"angles_deg = [70.0]",'angles_deg = [70.0, "x"]'),
     "segments[0].tendon_sets[1].angles_deg[1]: expected a finite number, got 'x'"),
    ('set count zero',
     rep(C,"count = 2","count = 0"),
     'segments[0].tendon_sets[0].count: must be >= 1, got 0'),
    ('set first type',
     rep(C,"first_angle_deg = 40.0",'first_angle_deg = "x"'),
     "segments[0].tendon_sets[0].first_angle_deg: expected a number, got 'x'"),
    ('seg geometry',
     "[[segments]]\njoints = 2\n[[segments.tendon_sets]]\ncount = 2\noffset_mm = 9\n",
     'segments: tendons[0]: offset 9 mm puts the hole outside disks[0] (radius 5 mm)'),
    ('loads unknown',
     E+"[loads]\nwind = 3\n",
     'loads.wind: unknown key (allowed: gravity_m_s2, point_forces, tip_force_N, tip_moment_Nm)'),
    ('tip moment len',
     E+"[loads]\ntip_moment_Nm = [0, 0]\n",
     'loads.tip_moment_Nm: expected a list of 3 numbers, got [0, 0]'),
    ('gravity inf',
     E+"[loads]\ngravity_m_s2 = [0, 0, inf]\n",
     'loads.gravity_m_s2[2]: expected a finite number, got inf'),
    ('force str',
     E+"[loads]\ntip_force_N = [0, 0, \"x\"]\n",
     "loads.tip_force_N[2]: expected a finite number, got 'x'"),
    ('pf not list',
     E+"[loads]\npoint_forces = 3\n",
     'loads.point_forces: expected [[loads.point_forces]] tables'),
    ('pf unknown',
     E+"[loads]\n[[loads.point_forces]]\ndisk = 1\nforce_N = [0, 0, 1]\npoint_mm = [0, 0, 0]\nspin = 1\n",
     'loads.point_forces[0].spin: unknown key (allowed: disk, force_N, point_mm)'),
    ('pf disk neg',
     E+"[loads]\n[[loads.point_forces]]\ndisk = -1\nforce_N = [0, 0, 1]\npoint_mm = [0, 0, 0]\n",
     'loads.point_forces[0].disk: must be >= 0, got -1'),
    ('pf force len',
     E+"[loads]\n[[loads.point_forces]]\ndisk = 1\nforce_N = [0, 1]\npoint_mm = [0, 0, 0]\n",
     'loads.point_forces[0].force_N: expected a list of 3 numbers, got [0, 1]'),
    ('pf point len',
     E+"[loads]\n[[loads.point_forces]]\ndisk = 1\nforce_N = [0, 0, 1]\npoint_mm = [0, 0]\n",
     'loads.point_forces[0].point_mm: expected a list of 3 numbers, got [0, 0]'),
    ('loads not a table', "loads = 3\n" + E, 'loads: expected a table, got int'),
]


@pytest.mark.parametrize("what, text, message", CASES, ids=[c[0] for c in CASES])
def test_the_whole_message(what, text, message):
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.loads_toml(text)
    assert str(info.value) == "<string>: " + message  # loads_toml's default source


@pytest.mark.parametrize("text", [
    rep(E, "mass_g = 0.5", "mass_g = 0.0"),  # a massless disk
    rep(C, "count = 2", "count = 1"),  # one tendon in a set
    E + "[loads]\n[[loads.point_forces]]\ndisk = 0\nforce_N = [0, 0, 1]\npoint_mm = [0, 0, 0]\n",  # on the base
    rep(C, "disk_mass_g = 0.625", "disk_mass_g = 0.0"),
    rep(C, "mass_g = 2.5", "mass_g = 0.0"),
], ids=["mass 0 g", "count 1", "point force on disk 0", "segment mass 0 g", "base mass 0 g"])
def test_values_at_the_edge_are_accepted(text):
    m = vnlkit.loads_toml(text)
    assert m.n_joints >= 1


def test_the_source_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(rep(E, "radius_mm = 4.75", "radius_mm = -1.0"))
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(p)
    assert str(info.value) == f"{p}: disks[1].radius_mm: must be positive, got -1"
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.loads_toml("[[disks]\n", source="here.toml")
    assert str(info.value).startswith("here.toml: not valid TOML: ")


def test_load_errors(tmp_path):
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load("paper-7")
    assert str(info.value) == "paper-7: no such file (built-in names: paper-1, paper-2, paper-3, paper-4, paper-5, paper-6)"
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(tmp_path / "none.toml")
    assert str(info.value) == f"{tmp_path / 'none.toml'}: no such file"  # a suffix: no built-in hint
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(tmp_path)
    assert str(info.value) == f"{tmp_path}: not a file"
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(3)
    assert str(info.value) == "Expected a manipulator, a file path or a built-in name, got int"
    bad = tmp_path / "bytes.toml"
    bad.write_bytes(b"name = '\xff'\n")
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.load(bad)
    assert str(info.value).startswith(f"{bad}: cannot read: ") and "utf-8" in str(info.value)


def test_a_non_ascii_file_reads_as_utf8(tmp_path):
    p = tmp_path / "name.toml"
    p.write_bytes(rep(E, 'name = "units"', 'name = "m\u00e9canisme \u03c6"').encode("utf-8"))
    assert vnlkit.load(p).name == "m\u00e9canisme \u03c6"


def test_the_writer_text(tmp_path):
    m = vnlkit.loads_toml(E)
    text = vnlkit.dumps_toml(m)
    lines = text.splitlines()
    assert lines[:3] == ['name = "units"', "", "[[disks]]  # base, fixed"]
    assert lines.count("[[disks]]") == 2  # the other disks carry no comment
    assert "[[joints]]  # joint 1: disk 0 / disk 1" in lines and "[[joints]]  # joint 2: disk 1 / disk 2" in lines
    assert "[[tendons]]  # tension 0" in lines and "[[tendons]]  # tension 2" in lines
    assert text.endswith("end_disk = 2\n") and not text.endswith("\n\n") and not text.startswith("\n")


def test_toml_floats():
    """``_num``: a float's shortest repr, which TOML reads back to the same double."""
    for x, s in [(12.0, "12.0"), (0.1, "0.1"), (1e16, "1e+16"), (-2.5e-300, "-2.5e-300"), (7, "7.0")]:
        assert _io._num(x) == s
        assert float(s) == x
    assert _io._num(math.inf) == "inf" and _io._num(-math.inf) == "-inf" and _io._num(math.nan) == "nan"


def test_huge_and_tiny_values_round_trip():
    """Values whose repr has an exponent (2e-06 mm, within vnlkit's length range) are written in a form TOML reads
    back."""
    m = vnlkit.loads_toml(E)
    d = m.tendon_offsets.copy()
    d[0] = 2e-9
    big = m.replace(tendon_offsets=d)
    text = vnlkit.dumps_toml(big)
    assert "offset_mm = 2e-06" in text
    once = vnlkit.loads_toml(text)  # (as test_io.py: an API value moves by <= 1 ulp once, then is exact)
    np.testing.assert_allclose(once.tendon_offsets, big.tendon_offsets, rtol=3e-16, atol=0)
    assert vnlkit.loads_toml(vnlkit.dumps_toml(once)) == once


@pytest.mark.parametrize("text, message", [
    (E + "[[segments]]\njoints = 1\n", "top level: mixes the explicit form ([[disks]], [[joints]], [[tendons]]) with "
                                      "the compact form ([base], [[segments]]); use one"),
    ('name = "x"\n', "top level: no manipulator: expected [[disks]], [[joints]] and [[tendons]], or [[segments]]"),
    # any one of the explicit tables makes the file explicit; [base] alone makes it compact
    ("[[disks]]\nlength_mm = 12.0\nradius_mm = 5.0\n", "joints: expected at least one [[joints]] table"),
    ("[[joints]]\norientation_deg = 0.0\ncurve_radius_mm = 6.0\n", "disks: expected at least one [[disks]] table"),
    ("[[tendons]]\nangle_deg = 0.0\noffset_mm = 3.0\nend_disk = 1\n", "disks: expected at least one [[disks]] table"),
    ("[base]\nlength_mm = 12.0\n", "segments: expected at least one [[segments]] table"),
    ("name = 3\n" + E.split("\n", 2)[2], "name: expected a string, got 3"),
    ("density_kg_m3 = 1000.0\n" + E, "density_kg_m3: give disk masses (mass_g) or a density, not both"),
], ids=["mixed", "empty", "disks only", "joints only", "tendons only", "base only", "name", "masses and density"])
def test_top_level_messages(text, message):
    with pytest.raises(vnlkit.FileFormatError) as info:
        vnlkit.loads_toml(text)
    assert str(info.value) == "<string>: " + message


def test_name_and_mass_source():
    assert vnlkit.loads_toml(E.split("\n", 2)[2]).name == ""  # no name: empty
    m = vnlkit.loads_toml(E)
    assert m.name == "units" and m.mass_note == "file (mass_g)"
    no_mass = E.replace("mass_g = 1.25\n", "").replace("mass_g = 0.5\n", "").replace("mass_g = 0.75\n", "")
    assert vnlkit.loads_toml(no_mass).mass_note.startswith("not given: default density")
    dens = vnlkit.loads_toml("density_kg_m3 = 2000.0\n" + no_mass)
    assert dens.mass_note == "density 2000 kg/m^3 times each disk's volume"
    assert vnlkit.loads_toml(C).mass_note == "file (mass_g)"

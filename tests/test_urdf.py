"""The URDF: generated from parameters, checked in, read back, validated."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import planar_pm as pp
from planar_pm._generated import FILE_DIGITS, generated_text_differences
from planar_pm.robots.rrr3 import urdf


@pytest.mark.generated_numbers
def test_checked_in_urdf_equals_generated():
    """Number by number to one last digit (the file is the same on every CPU)."""
    params = pp.RRR3Params.paper()
    diffs = generated_text_differences(urdf.PAPER_URDF.read_text(), urdf.generate_urdf_text(params))
    assert not diffs, f"urdf/planar_3rrr.urdf is stale: regenerate with `make urdf`: {diffs}"
    mesh = urdf.URDF_DIR / urdf.PLATFORM_MESH
    diffs = generated_text_differences(mesh.read_text(), urdf.generate_platform_mesh_text(params))
    assert not diffs, f"{mesh} is stale: {diffs}"


def test_read_back_paper_params():
    got = urdf.read_params(urdf.PAPER_URDF)
    want = pp.RRR3Params.paper()
    for name in ("l1", "l2", "lc1", "lc2", "m1", "m2", "I1", "I2", "l3", "psi"):
        np.testing.assert_allclose(
            getattr(got, name), getattr(want, name), rtol=1e-14, err_msg=name
        )
    # sqrt(3)/2 is written to FILE_DIGITS significant digits (the same on every CPU)
    np.testing.assert_allclose(got.base, want.base, rtol=0, atol=10.0**-FILE_DIGITS)
    assert (got.mp, got.Ip) == (want.mp, want.Ip)


def test_pinocchio_model_holds_the_parameters(robot):
    p = robot.params
    m = robot.model
    for i in range(3):
        for link, mass, inertia, lc in (("link1", p.m1, p.I1, p.lc1), ("link2", p.m2, p.I2, p.lc2)):
            jid = m.getJointId(f"leg{i + 1}_{'active' if link == 'link1' else 'passive'}")
            Y = m.inertias[jid]
            assert Y.mass == pytest.approx(mass[i])
            np.testing.assert_allclose(Y.lever, [lc[i], 0, 0], atol=1e-15)
            assert Y.inertia[2, 2] == pytest.approx(inertia[i])
    Y = m.inertias[m.getJointId("platform_phi")]
    assert (Y.mass, Y.inertia[2, 2]) == pytest.approx((p.mp, p.Ip))


def test_a_users_urdf_drives_everything(tmp_path):
    """Edit the masses and a length in the file: params and Pinocchio follow."""
    text = urdf.PAPER_URDF.read_text()
    text = text.replace('<mass value="3.84"/>', '<mass value="4.84"/>')
    text = re.sub(
        r'(<joint name="leg2_passive".*?<origin xyz=")0.4 ', r"\g<1>0.45 ", text, flags=re.S
    )
    path = tmp_path / "mine.urdf"
    path.write_text(text)
    robot = pp.RRR3Robot.from_urdf(path)
    assert robot.params.mp == 4.84
    assert robot.params.l1 == (0.4, 0.45, 0.4)
    Y = robot.model.inertias[robot.model.getJointId("platform_phi")]
    assert Y.mass == pytest.approx(4.84)
    q = robot.configuration_from_pose([0.5, 0.3, 0.1])
    assert np.abs(robot.loop_closure_residual(q)).max() < 1e-12


def test_write_and_from_params_agree(tmp_path):
    params = pp.RRR3Params.paper().with_payload(2.0, 0.02).replace(l3=(0.2, 0.21, 0.19))
    path = urdf.write_urdf(params, tmp_path / "robot.urdf")
    assert (tmp_path / "meshes" / "platform.stl").is_file()
    a, b = pp.RRR3Robot.from_urdf(path), pp.RRR3Robot.from_params(params)
    np.testing.assert_allclose(a.params.l3, params.l3, rtol=1e-14)
    q = a.configuration_from_pose([0.5, 0.3, 0.1])
    np.testing.assert_allclose(a.loop_closure_residual(q), b.loop_closure_residual(q), atol=1e-15)
    pin_q = a.to_pinocchio(q)
    np.testing.assert_allclose(
        pin.crba(a.model, a.model.createData(), pin_q),
        pin.crba(b.model, b.model.createData(), pin_q),
    )


def test_visual_geometry(robot):
    vm = robot.visual_model
    names = [g.name for g in vm.geometryObjects]
    assert sum(n.startswith("leg") for n in names) == 12  # rod + joint disc per link
    plate = vm.geometryObjects[vm.getGeometryId("platform_0")]
    assert plate.meshPath.endswith("meshes/platform.stl")
    gen = pp.RRR3Robot.from_params(pp.RRR3Params.paper()).visual_model
    assert gen.ngeoms == vm.ngeoms


def _edit(tmp_path: Path, fn) -> Path:
    from lxml import etree

    tree = etree.parse(str(urdf.PAPER_URDF))
    fn(tree.getroot())
    path = tmp_path / "edited.urdf"
    tree.write(str(path))
    return path


def test_missing_joint_is_listed(tmp_path):
    def drop(root):
        for j in root.findall("joint"):
            if j.get("name") == "leg2_passive":
                root.remove(j)

    with pytest.raises(
        pp.UrdfError, match=r"missing expected joints; missing: leg2_passive; found: leg1_active"
    ) as info:
        pp.RRR3Robot.from_urdf(_edit(tmp_path, drop))
    assert info.value.missing == ("leg2_passive",)
    assert "platform_phi" in info.value.found


def test_missing_frame_is_listed(tmp_path):
    def drop(root):
        for j in root.findall("joint"):
            if j.get("name") == "platform_c3_joint":
                root.remove(j)
        for link in root.findall("link"):
            if link.get("name") == "platform_c3":
                root.remove(link)

    with pytest.raises(pp.UrdfError, match="missing expected frames .links.; missing: platform_c3"):
        pp.RRR3Robot.from_urdf(_edit(tmp_path, drop))


def _set(name, attr_path, key, value):
    def fn(root):
        for j in root:
            if j.tag in ("link", "joint") and j.get("name") == name:
                el = j.find(attr_path) if attr_path else j
                el.set(key, value)

    return fn


@pytest.mark.parametrize(
    ("edit", "pattern"),
    [
        (
            _set("leg1_active", None, "type", "continuous"),
            "'leg1_active' must be revolute, is 'continuous'",
        ),
        (
            _set("leg1_passive", "axis", "xyz", "1 0 0"),
            r"'leg1_passive' must have axis \(0.0, 0.0, 1.0\)",
        ),
        (
            _set("platform_x", "axis", "xyz", "0 1 0"),
            r"'platform_x' must have axis \(1.0, 0.0, 0.0\)",
        ),
        (_set("leg1_active", "origin", "rpy", "0 0 0.3"), "'leg1_active' origin must not rotate"),
        (
            _set("leg1_link1", "inertial/origin", "xyz", "0.2 0.01 0"),
            "centre of mass must lie on the link's x axis",
        ),
        (
            _set("platform", "inertial/origin", "xyz", "0.01 0 0"),
            "centre of mass must lie at the platform origin P",
        ),
        (
            _set("leg1_tip_joint", "origin", "xyz", "0.6 0.1 0"),
            "'leg1_tip_joint' must lie on its parent's x axis",
        ),
        (_set("leg3_link2", "inertial/mass", "value", "-1"), r"invalid parameter 'm2'.*\(leg 3\)"),
    ],
)
def test_structure_errors(tmp_path, edit, pattern):
    with pytest.raises(pp.PlanarPMError, match=pattern):
        pp.RRR3Robot.from_urdf(_edit(tmp_path, edit))


def test_unreadable_files(tmp_path):
    with pytest.raises(pp.UrdfError, match="no such file"):
        pp.RRR3Robot.from_urdf(tmp_path / "absent.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(pp.UrdfError, match="bad.urdf: "):
        pp.RRR3Robot.from_urdf(bad)


def test_pinocchio_model_check(robot):
    """A model with an extra joint (not the 9 expected) is refused."""
    model = pin.Model(robot.model)
    model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "extra")
    with pytest.raises(
        pp.UrdfError, match=r"exactly the 9 one-coordinate joints .* nq = 10.*found: .*extra"
    ):
        pp.RRR3Robot(model, robot.params)


def test_paper_robot_without_the_checked_in_file(monkeypatch, tmp_path):
    """A wheel has no urdf/ folder: RRR3Robot.paper() generates the same model."""
    monkeypatch.setattr(pp.robots.rrr3.robot, "PAPER_URDF", tmp_path / "absent.urdf")
    robot = pp.RRR3Robot.paper()
    assert robot.urdf_path is None
    q = robot.configuration_from_pose([0.5, 0.3, 0.1])
    ref = pp.RRR3Robot.from_urdf(urdf.PAPER_URDF)
    np.testing.assert_allclose(
        robot.loop_closure_residual(q), ref.loop_closure_residual(q), atol=1e-15
    )


DATA = Path(__file__).resolve().parent.parent / "examples" / "data"


def _two_rpr(tmp_path, old="", new="", loops_old="", loops_new=""):
    """examples/data/two_rpr with one text replaced in its URDF or its loop file."""
    text = (DATA / "two_rpr.urdf").read_text()
    loops = (DATA / "two_rpr.yaml").read_text()
    assert old in text and loops_old in loops, (old, loops_old)
    (tmp_path / "r.urdf").write_text(text.replace(old, new, 1) if old else text)
    (tmp_path / "r.yaml").write_text(loops.replace(loops_old, loops_new, 1) if loops_old else loops)
    return tmp_path / "r.urdf", tmp_path / "r.yaml"


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [  # what urdfdom prints and builds a model without (a link of no inertia): refused
        ('<mass value="0.5"/>', '<mass value="0.5x"/>', r"mass \[0.5x\] is not a float"),
        ('<mass value="0.5"/>', '<mass value="-0.5"/>', r"link leg1_rod: mass -0.5 is not >= 0"),
        ('ixx="0.0035" ixy="0"', 'ixx="0.0035" ixy="0.01"', "not positive semi-definite"),
        # what it cannot build: its own words, not only Pinocchio's "not a valid URDF model"
        ('type="prismatic">', 'type="prismatc">', r"no known type \[prismatc\]"),
    ],
)
def test_a_urdf_the_parser_reads_in_part_is_refused_with_its_words(
    tmp_path, capfd, old, new, pattern
):
    """urdfdom reports a malformed element on stderr, and builds a model without it:
    the loader reads what it prints, and refuses the file with those words."""
    urdf_path, loops = _two_rpr(tmp_path, old, new)
    with pytest.raises(pp.UrdfError, match=pattern):
        pp.load_robot(urdf_path, loops=loops)
    capfd.readouterr()
    robot = pp.load_robot(DATA / "two_rpr.urdf", loops=DATA / "two_rpr.yaml")  # quietly
    assert robot.nq == 4 and capfd.readouterr().err == ""


def test_a_loop_file_names_its_mistake(tmp_path):
    """Two frames of one body in a loop, a loop file without closed_loop, a chain out of
    the plane: each refused with what is wrong, not only the mobility count."""
    with pytest.raises(pp.MechanismError, match=r"closed_loop 1 \(effector, leg1_rod\): both "):
        pp.load_robot(
            *_two_rpr(
                tmp_path, loops_old="[[effector, leg2_tip]]", loops_new="[[effector, leg1_rod]]"
            )
        )
    with pytest.raises(pp.MechanismError, match="closed_loop: missing"):
        pp.load_robot(
            *_two_rpr(tmp_path, loops_old="closed_loop: [[effector, leg2_tip]]", loops_new="")
        )
    pivot = '<axis xyz="0 0 1"/>'
    urdf_text = (DATA / "two_rpr.urdf").read_text()
    assert urdf_text.count(pivot) >= 1
    (tmp_path / "r.urdf").write_text(urdf_text.replace(pivot, '<axis xyz="1 0 0"/>', 1))
    (tmp_path / "r.yaml").write_text((DATA / "two_rpr.yaml").read_text())
    with pytest.raises(
        pp.MechanismError, match=r"not planar: revolute joint \w+'s axis \(1, 0, 0\)"
    ):
        pp.load_robot(tmp_path / "r.urdf", loops=tmp_path / "r.yaml")


def test_newtons_inverse_kinematics_keeps_the_strokes(tmp_path):
    """A robot from files solves its poses by Newton, which knows no joint limits: a
    solution beyond a prismatic stroke is out of reach there, as the maps and the
    shipped 3-RPR's closed form say (in_workspace, pose_configuration, check_path)."""
    robot = pp.load_robot(DATA / "two_rpr.urdf", loops=DATA / "two_rpr.yaml")
    far = [0.9, 0.9]  # |A1 E| = 1.27 m > the 0.9 m stroke; Newton assembles it anyway
    assert robot.within_limits(robot.pose_configuration(robot.home_pose))[0]
    with pytest.raises(
        pp.UnreachablePoseError,
        match=r"puts joint leg\d_slider at 1\.\d+, "
        r"outside its range \[0\.25, 0\.9\]",
    ):
        robot.pose_configuration(far, check=False)
    assert robot.in_workspace(robot.home_pose) and not robot.in_workspace(far)
    assert not robot.check_path([robot.home_pose, far]).ok
    assert robot.check_path([robot.home_pose]).ok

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

"""One error family: every class in workbench/core/errors.py, a specific one for each kind of failure."""

import importlib
import json
import pkgutil
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import workbench
import workbench as wb
from workbench.core import errors
from workbench.core.instrument.sensor_mapping import SensorMapping
from workbench.core.model import DEFAULT_MODEL


def every_module():
    for info in pkgutil.walk_packages(workbench.__path__, "workbench."):
        yield importlib.import_module(info.name)


def subclasses(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from subclasses(sub)


def test_every_error_class_of_the_family_is_in_errors_py():
    list(every_module())  # import all, so that a class defined anywhere is seen
    outside = sorted(f"{c.__module__}.{c.__name__}" for c in subclasses(errors.WorkbenchError) if c.__module__ != errors.__name__)
    assert outside == []


def test_no_module_raises_the_bare_base_class():
    raised = [
        f"{path.relative_to(Path(workbench.__file__).parent)}:{n}"
        for path in Path(workbench.__file__).parent.rglob("*.py")
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if re.search(r"raise WorkbenchError\b", line)
    ]
    assert raised == []


def test_each_class_says_what_it_is_for():
    for cls in subclasses(errors.WorkbenchError):
        assert cls.__doc__ and len(cls.__doc__.split()) >= 5, cls


# Each check that a person's input can reach raises a member of the family, which names the value at fault
# (the audit of the bare ValueErrors): a ValueError still, so that code that caught one goes on working.


def two_joints(site=False):
    """A root and one child (and, with ``site``, a fixed site on the root beside that child)."""
    names, parents, offsets = ("root", "arm"), (-1, 0), [[0.0, 0, 0], [0, 10, 0]]
    if site:
        names, parents, offsets = names + ("tip",), parents + (0,), offsets + [[0, 0, 5]]
    return wb.Skeleton(names=names, parents=parents, offsets=np.array(offsets), n_joints=2)


def still(skeleton, frames=3):
    return np.tile([1.0, 0, 0, 0], (frames, skeleton.n_joints, 1)), np.zeros((frames, 3))


def raises(cls, match):
    """`pytest.raises` for a family member that is also a ValueError."""
    assert issubclass(cls, wb.WorkbenchError) and issubclass(cls, ValueError)
    return pytest.raises(cls, match=match)


def test_the_new_array_error_is_exported_beside_the_others():
    assert wb.ArrayError is errors.ArrayError and "ArrayError" in wb.__all__
    assert "ArrayError" in workbench.core.__all__


def test_arrays_of_the_wrong_shape_are_array_errors():
    with raises(wb.ArrayError, match=r"a must have shape \(\.\.\., 4\), got \(3,\)"):
        wb.quat.quat_mul(np.zeros(3), np.zeros(4))
    with raises(wb.ArrayError, match="Euler sequence 'XYQ'"):
        wb.quat.quat_from_euler([0.0, 0, 0], "XYQ")
    with raises(wb.ArrayError, match=r"got offsets \(2, 2\) and 2 parents"):
        wb.forward_kinematics(np.tile([1.0, 0, 0, 0], (1, 2, 1)), np.zeros((2, 2)), [-1, 0])
    blender = wb.StreamBlender(length=8, hop=4)
    with raises(wb.ArrayError, match=r"got \(7, 2, 4\)"):
        blender.push(np.zeros((7, 2, 4)))
    blender.push(np.tile([1.0, 0, 0, 0], (8, 2, 1)))
    with raises(wb.ArrayError, match="sequence has 3 joints, the stream has 2"):
        blender.push(np.tile([1.0, 0, 0, 0], (8, 3, 1)))
    with raises(wb.ArrayError, match=r"got \(0, 8, 2, 4\)"):
        wb.blend_sequences(np.zeros((0, 8, 2, 4)))
    with raises(wb.ArrayError, match=r"excitation must be \(samples, 8\), got \(10, 5\)"):
        wb.ModalBank(wb.BankConfig(rings=2, per_ring=4)).render(np.zeros((10, 5)))


def test_a_motion_made_of_unusable_arrays_is_an_array_error():
    skeleton = two_joints()
    rotations, root = still(skeleton)
    with raises(wb.ArrayError, match=r"motion 'mine' of 2 joints .* got \(3, 2, 4\) and \(2, 3\)"):
        wb.Motion(skeleton, rotations, root[:2], 50.0, "mine")
    rotations[1, 1, 2] = np.nan
    with raises(wb.ArrayError, match="rotations must be finite, frame 1 is not"):
        wb.Motion(skeleton, rotations, root, 50.0, "mine")
    rotations[1, 1] = 0.0
    with raises(wb.ArrayError, match=r"zero-length quaternion \(frame 1, joint 1\)"):
        wb.Motion(skeleton, rotations, root, 50.0)


def test_a_model_given_windows_or_latents_of_the_wrong_shape_says_so():
    model = wb.load_model()
    c = model.config
    with raises(wb.ArrayError, match=rf"got \(1, {c.seq_len + 1}, {c.n_joints}, 4\)"):
        model.encode(np.zeros((1, c.seq_len + 1, c.n_joints, 4)))
    with raises(wb.ArrayError, match=r"latent vectors must be .* got \(1, 3\)"):
        model.decode(np.zeros((1, 3)))
    with raises(wb.ArrayError, match=r"a pose sequence must be .* got \(2, 2, 4\)"):
        model.codec.encode(np.zeros((2, 2, 4)))
    with raises(wb.ArrayError, match=r"a latent vector must be .* got \(3,\)"):
        model.codec.decode(np.zeros(3))


def test_the_torch_network_given_the_wrong_shape_says_so():
    torch = pytest.importorskip("torch")
    network = wb.AdversarialAutoencoder(wb.ModelConfig())
    with raises(wb.ArrayError, match=r"pose sequences must be \(B, 8, .*got \(1, 2, 3\)"):
        network.encode(torch.zeros(1, 2, 3))


def test_control_values_out_of_range_are_control_errors():
    with raises(wb.ControlError, match="hop must be between 1 and the sequence length 8, got 9"):
        wb.StreamBlender(length=8, hop=9)
    with raises(wb.ControlError, match=r"pole must be in \[0, 1\) or None, got 1.0"):
        wb.HopNotch(hop=4, pole=1.0)
    with raises(wb.ControlError, match="rings must be at least 1 and per_ring at least 3, got 0 x 10"):
        wb.BankConfig(rings=0)
    bank = wb.ModalBank(wb.BankConfig(rings=2, per_ring=4, frequencies=np.ones(3)))
    with raises(wb.ControlError, match=r"frequencies must be \(2, 4\), got \(3,\)"):
        bank.render(np.zeros((10, 8)))
    with raises(wb.ControlError, match=r"smoothing must be in \[0, 1\), got 1.5"):
        SensorMapping(smoothing=1.5)
    with raises(wb.ControlError, match="fps must be positive, got 0"):
        wb.load_motion("deepmimic:dance_a", fps=0)
    with raises(wb.ControlError, match="fps must be positive, got -5"):
        wb.resample_by_time([0.0, 0.02], np.tile([1.0, 0, 0, 0], (2, 1, 1)), np.zeros((2, 3)), -5)


@pytest.mark.parametrize(
    "names, parents, offsets, n_joints, match",
    [
        (("root", "arm"), (-1,), [[0, 0, 0], [0, 1, 0]], 2, r"skeleton of 2 points needs 2 parents .* got 1"),
        (("root", "arm"), (0, 0), [[0, 0, 0], [0, 1, 0]], 2, "point 0 must be the root joint .* got parent 0"),
        (("root", "arm"), (-1, 0), [[0, 0, 0], [0, 1, 0]], 3, "n_joints between 1 and 2, .* n_joints 3"),
        (("root", "arm"), (-1, 1), [[0, 0, 0], [0, 1, 0]], 2, "point 'arm': parent 1 must be an earlier joint"),
        (("root", "arm", "arm"), (-1, 0, 1), [[0, 0, 0], [0, 1, 0], [0, 1, 0]], 3, "more than one is called 'arm'"),
    ],
)
def test_a_joint_tree_that_is_not_one_is_a_skeleton_error(names, parents, offsets, n_joints, match):
    with raises(wb.SkeletonError, match=match):
        wb.Skeleton(names=names, parents=parents, offsets=np.array(offsets, float), n_joints=n_joints)


def test_a_model_card_with_a_broken_tree_names_the_card_field(tmp_path):
    folder = tmp_path / "model"
    shutil.copytree(DEFAULT_MODEL, folder)
    card = json.loads((folder / "card.json").read_text())
    card["skeleton"]["names"][1] = card["skeleton"]["names"][0]
    (folder / "card.json").write_text(json.dumps(card))
    with pytest.raises(wb.ModelFileError, match=r"card field 'skeleton': point names must be unique") as caught:
        wb.load_model(folder)
    assert "lacks" not in str(caught.value)


def test_a_motion_that_cannot_be_written_as_asked_says_why(tmp_path):
    skeleton = two_joints(site=True)
    motion = wb.Motion(skeleton, *still(skeleton), 50.0, "mine")
    with raises(wb.SkeletonError, match="site 'tip' can only be written as the single End Site of a leaf joint"):
        wb.save_bvh(motion, tmp_path / "site.bvh")
    plain = wb.Motion(two_joints(), *still(two_joints()), 50.0, "mine")
    with raises(wb.MotionFileError, match=r"furlong.bvh: unit must be one of .*got 'furlong', '\+Y'"):
        wb.save_bvh(plain, tmp_path / "furlong.bvh", unit="furlong")


def test_a_simulated_sensor_with_an_unknown_protocol_or_format_says_which():
    from workbench.devices import bno055_sim

    if not bno055_sim.AVAILABLE:
        pytest.skip(bno055_sim.NOT_AVAILABLE)
    with pytest.raises(errors.SensorError, match="protocol must be 'uart' or 'text', got 'usb'"):
        bno055_sim.Bno055Simulator(protocol="usb")
    with pytest.raises(errors.SensorError, match="text format must be one of .*got 'hex'"):
        bno055_sim.Bno055Simulator(protocol="text", text_format="hex")

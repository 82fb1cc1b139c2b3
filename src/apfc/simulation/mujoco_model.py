"""A MuJoCo model (MJCF) of an apfc robot carrying its payload: an independent plant.

`build_mjcf(robot, m, I)` writes the arm with the payload appended as a body (mass m,
inertia I*eye(3) about its centre of mass, at the payload point), one `<motor>` per joint
in the robot's joint order, no contacts, no limits, no damping or friction loss. Each
joint's armature (rotor inertia reflected to the joint) is the pinocchio model's
`armature`, or the `armature` given. Its dynamics equal those of
`robot.augmented_model(m, I)` (tests/test_mujoco_model.py).

The payload body sits at the payload frame (its axes and origin), and its inertial frame at
the payload's centre of mass, `robot.payload_offset` in that frame: a payload event (the C++
MuJoCo plant's setPayload) rewrites body_mass, body_inertia and body_ipos alone.

Two sources for the arm's kinematics and inertias:

- default: the robot's own `pinocchio.Model`. Every joint becomes a body placed at the
  joint placement, carrying pinocchio's inertia of that joint (fixed links, and joints
  locked by `buildReducedModel`, are already merged into it). This works for any
  `apfc.Robot`, with or without a URDF, and sidesteps the URDF importer.
- `urdf_path=...`: MuJoCo's own URDF importer reads the file (meshes stripped, static
  links kept as bodies, joints the robot does not drive made fixed at q = 0). This checks
  pinocchio's URDF parsing against MuJoCo's, independently.

Either way the XML is written here, with every number in full (round-trip) precision:
MuJoCo's own writers (`mj_saveLastXML`, `MjSpec.to_xml`) print 6 significant digits, which
alone would put errors of ~1e-6 into the mass matrix.

Integrator: `implicitfast`. MuJoCo's `Euler` is semi-implicit (v1 = v0 + h a(q0, v0),
q1 = q0 + h v1) with only joint damping implicit; `implicitfast` also treats every other
velocity-dependent force (actuator gains, damping added later) implicitly and skips only the
Coriolis derivatives. In this model nothing is velocity dependent, so both give the same
step; `implicitfast` stays the implicit-in-velocity Euler of the apfc plant if a later
plant adds damping or velocity feedback in MuJoCo. MuJoCo recommends it for new models.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio

from apfc.robot import Robot, check_payload

import mujoco

PAYLOAD_BODY = "apfc_payload"
"""Name of the payload body (and of the site at its centre of mass)."""

INTEGRATORS = ("implicitfast", "Euler", "implicit", "RK4")

# pinocchio joint type -> (MuJoCo joint type, axis in the joint frame)
_AXIS_JOINTS = {
    "JointModelRX": ("hinge", (1.0, 0.0, 0.0)),
    "JointModelRY": ("hinge", (0.0, 1.0, 0.0)),
    "JointModelRZ": ("hinge", (0.0, 0.0, 1.0)),
    "JointModelRUBX": ("hinge", (1.0, 0.0, 0.0)),
    "JointModelRUBY": ("hinge", (0.0, 1.0, 0.0)),
    "JointModelRUBZ": ("hinge", (0.0, 0.0, 1.0)),
    "JointModelPX": ("slide", (1.0, 0.0, 0.0)),
    "JointModelPY": ("slide", (0.0, 1.0, 0.0)),
    "JointModelPZ": ("slide", (0.0, 0.0, 1.0)),
}
_UNALIGNED_JOINTS = {
    "JointModelRevoluteUnaligned": "hinge",
    "JointModelPrismaticUnaligned": "slide",
}
_URDF_MOVABLE = ("revolute", "continuous", "prismatic")


@dataclass
class _Body:
    """One MJCF body, in its parent's frame. `parent` indexes the list, -1 is the world."""

    name: str
    parent: int
    pos: np.ndarray
    quat: np.ndarray  # w, x, y, z
    mass: float
    com: np.ndarray
    fullinertia: np.ndarray | None = None  # (ixx, iyy, izz, ixy, ixz, iyz) about the COM
    iquat: np.ndarray | None = None  # principal axes, with diaginertia
    diaginertia: np.ndarray | None = None
    joint: tuple[str, str, np.ndarray] | None = None  # (name, "hinge" | "slide", axis)


def _require_mujoco():
    return mujoco


def _check_robot(robot) -> Robot:
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be an apfc.Robot, got {type(robot).__name__}")
    return robot


def _quat_wxyz(rotation) -> np.ndarray:
    x, y, z, w = pinocchio.Quaternion(np.asarray(rotation, dtype=float)).coeffs()
    return np.array([w, x, y, z])


def _joint_kind(joint_model) -> tuple[str, np.ndarray]:
    kind = joint_model.shortname()
    if kind in _AXIS_JOINTS:
        mj_type, axis = _AXIS_JOINTS[kind]
        return mj_type, np.array(axis)
    if kind in _UNALIGNED_JOINTS:
        return _UNALIGNED_JOINTS[kind], np.array(joint_model.extract().axis, dtype=float)
    raise ValueError(
        f"joint type {kind} has no MuJoCo hinge/slide equivalent; apfc.simulation.mujoco_model "
        "supports revolute (bounded or not) and prismatic joints"
    )


def _link_name(model: pinocchio.Model, joint_id: int) -> str:
    """The child link of a joint (its BODY frame sitting on the joint), else the joint name."""
    for frame in model.frames:
        if (
            frame.type == pinocchio.FrameType.BODY
            and frame.parentJoint == joint_id
            and model.frames[frame.parentFrame].type == pinocchio.FrameType.JOINT
            and frame.placement.isIdentity()
        ):
            return frame.name
    return f"{model.names[joint_id]}_body"


# -- the arm, from pinocchio ---------------------------------------------------------------
def _bodies_from_pinocchio(robot: Robot) -> tuple[list[_Body], int, pinocchio.SE3]:
    """Bodies of the arm, and where the payload frame sits: (body index, placement in it)."""
    model = robot.pinocchio_model()
    bodies: list[_Body] = []
    index_of_joint = {0: -1}
    for joint_id in range(1, model.njoints):
        joint_model = model.joints[joint_id]
        mj_type, axis = _joint_kind(joint_model)
        placement = model.jointPlacements[joint_id]
        inertia = model.inertias[joint_id]
        I = np.asarray(inertia.inertia)
        index_of_joint[joint_id] = len(bodies)
        bodies.append(_Body(
            name=_link_name(model, joint_id),
            parent=index_of_joint[model.parents[joint_id]],
            pos=np.array(placement.translation),
            quat=_quat_wxyz(placement.rotation),
            mass=float(inertia.mass),
            com=np.array(inertia.lever),
            fullinertia=np.array([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]),
            joint=(model.names[joint_id], mj_type, axis),
        ))
    frame = model.frames[model.getFrameId(robot.payload_frame)]
    if frame.parentJoint == 0:
        raise ValueError(f"payload frame {robot.payload_frame!r} is fixed to the world")
    return bodies, index_of_joint[frame.parentJoint], frame.placement


# -- the arm, from MuJoCo's URDF importer ----------------------------------------------------
def _prepared_urdf(robot: Robot, urdf_path) -> str:
    """The URDF without meshes, with the joints the robot does not drive made fixed."""
    path = Path(urdf_path)
    if not path.is_file():
        raise ValueError(f"URDF file '{path}' does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise ValueError(f"'{path}' is not valid XML: {error}") from None
    if root.tag != "robot":
        raise ValueError(f"'{path}' is not a URDF (root element <{root.tag}>)")
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for element in root.findall("mujoco"):
        root.remove(element)
    driven = set(robot.joint_names)
    movable = set()
    for joint in root.iter("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind in ("floating", "planar"):
            raise ValueError(f"URDF joint {name!r} is {kind}: not an arm joint")
        if kind in _URDF_MOVABLE:
            if name in driven:
                movable.add(name)
            else:  # locked, as pinocchio.buildReducedModel does at q = 0
                joint.set("type", "fixed")
    missing = [name for name in robot.joint_names if name not in movable]
    if missing:
        raise ValueError(f"'{path}' has no movable joint named {', '.join(missing)}")
    extension = ET.SubElement(root, "mujoco")
    # Keep every link as a body (fusestatic off), and every inertia as given.
    ET.SubElement(extension, "compiler", {
        "fusestatic": "false", "balanceinertia": "false", "discardvisual": "false",
        "inertiafromgeom": "false", "boundmass": "0", "boundinertia": "0",
    })
    return ET.tostring(root, encoding="unicode")


def _bodies_from_urdf(robot: Robot, urdf_path) -> tuple[list[_Body], int, pinocchio.SE3]:
    mj = _require_mujoco()
    urdf = _prepared_urdf(robot, urdf_path)
    try:
        m0 = mj.MjModel.from_xml_string(urdf)
    except ValueError as error:
        raise ValueError(f"MuJoCo cannot import '{urdf_path}': {error}") from None
    bodies = []
    for body_id in range(1, m0.nbody):
        joint = None
        if m0.body_jntnum[body_id] > 1:
            raise ValueError(f"body {m0.body(body_id).name!r} has several joints")
        if m0.body_jntnum[body_id] == 1:
            jid = m0.body_jntadr[body_id]
            mj_type = {int(mj.mjtJoint.mjJNT_HINGE): "hinge",
                       int(mj.mjtJoint.mjJNT_SLIDE): "slide"}.get(int(m0.jnt_type[jid]))
            if mj_type is None or np.any(m0.jnt_pos[jid] != 0.0):
                raise ValueError(f"joint {m0.joint(jid).name!r} is not a URDF hinge/slide")
            joint = (m0.joint(jid).name, mj_type, np.array(m0.jnt_axis[jid]))
        bodies.append(_Body(
            name=m0.body(body_id).name,
            parent=int(m0.body_parentid[body_id]) - 1,
            pos=np.array(m0.body_pos[body_id]),
            quat=np.array(m0.body_quat[body_id]),
            mass=float(m0.body_mass[body_id]),
            com=np.array(m0.body_ipos[body_id]),
            iquat=np.array(m0.body_iquat[body_id]),
            diaginertia=np.array(m0.body_inertia[body_id]),
            joint=joint,
        ))
    # Attach the payload to the payload frame's own link if MuJoCo kept it as a body;
    # otherwise to the body of its parent joint, at pinocchio's placement in that joint.
    model = robot.pinocchio_model()
    frame = model.frames[model.getFrameId(robot.payload_frame)]
    names = [body.name for body in bodies]
    if frame.type == pinocchio.FrameType.BODY and frame.name in names:
        return bodies, names.index(frame.name), pinocchio.SE3.Identity()
    joint_name = model.names[frame.parentJoint]
    jid = mj.mj_name2id(m0, mj.mjtObj.mjOBJ_JOINT, joint_name)
    if jid < 0:
        raise ValueError(f"the URDF has no joint {joint_name!r} carrying the payload frame")
    return bodies, int(m0.jnt_bodyid[jid]) - 1, frame.placement


# -- the MJCF ------------------------------------------------------------------------------
def _num(x) -> str:
    value = float(x)
    if value == 0.0:
        return "0"
    text = repr(value)  # the shortest string that reads back as exactly this double
    return text[:-2] if text.endswith(".0") else text


def _vec(values) -> str:
    return " ".join(_num(x) for x in values)


def _unique(name: str, taken: set[str]) -> str:
    candidate, n = name, 1
    while candidate in taken:
        n += 1
        candidate = f"{name}_{n}"
    taken.add(candidate)
    return candidate


def _check_options(timestep, integrator) -> tuple[float, str]:
    if isinstance(timestep, bool) or not isinstance(timestep, (int, float, np.number)):
        raise ValueError(f"timestep must be a number, got {timestep!r}")
    if not (math.isfinite(timestep) and timestep > 0.0):
        raise ValueError(f"timestep must be positive and finite, got {timestep}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    return float(timestep), integrator


def _check_armature(robot: Robot, armature) -> np.ndarray:
    """One armature per velocity coordinate, in robot joint order: `armature`, or the
    pinocchio model's own (zero unless the robot was built with rotor inertias)."""
    if armature is None:
        return np.array(robot.pinocchio_model().armature, dtype=float)
    try:
        values = np.array(armature, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"armature must be a list of numbers, got {armature!r}") from None
    if values.shape != (robot.nv,):
        raise ValueError(f"armature needs one value per joint ({robot.nv}), got {values.size}")
    if not np.all(np.isfinite(values)) or np.any(values < 0.0):
        raise ValueError(f"armature must be finite and >= 0, got {values.tolist()}")
    return values


def build_mjcf(robot: Robot, mass: float, inertia: float, urdf_path=None, *,
               timestep: float = 1e-4, integrator: str = "implicitfast",
               armature=None) -> str:
    """MJCF of `robot` carrying a payload of mass `mass` and isotropic inertia `inertia`
    (about its centre of mass, at `robot.payload_offset` in `robot.payload_frame`).

    The arm comes from the robot's pinocchio model, or, if `urdf_path` is given, from
    MuJoCo's import of that URDF. One motor (gear 1, unlimited) per joint in
    `robot.joint_names` order; contacts disabled and no geometry; no joint limits,
    damping or friction loss; the robot's gravity. `armature` (kg m^2 or kg, one per joint
    in robot order) is each joint's MuJoCo armature; by default the pinocchio model's.
    ValueError on bad input.
    """
    robot = _check_robot(robot)
    mass, inertia = check_payload(mass, inertia)
    timestep, integrator = _check_options(timestep, integrator)
    armature = _check_armature(robot, armature)
    if urdf_path is None:
        bodies, parent, frame_placement = _bodies_from_pinocchio(robot)
    else:
        bodies, parent, frame_placement = _bodies_from_urdf(robot, urdf_path)

    root = ET.Element("mujoco", model=robot.name or "robot")
    _add_settings(root, robot, timestep, integrator)
    worldbody = ET.SubElement(root, "worldbody")
    body_names, joint_names = {"world"}, set()
    elements = _add_arm(worldbody, robot, bodies, armature, body_names, joint_names)
    _add_payload(elements[parent], robot, frame_placement, mass, inertia, body_names)
    actuator = ET.SubElement(root, "actuator")
    for name in robot.joint_names:
        if name not in joint_names:
            raise ValueError(f"the model has no joint {name!r} (robot joints: {robot.joint_names})")
        ET.SubElement(actuator, "motor", name=f"{name}_motor", joint=name)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def _add_settings(root: ET.Element, robot: Robot, timestep: float, integrator: str) -> None:
    """The compiler, the option and the defaults: inertias as given, contacts off, joints
    without limits, damping, stiffness or friction loss, motors without limits."""
    ET.SubElement(root, "compiler", {
        "angle": "radian", "inertiafromgeom": "false", "balanceinertia": "false",
        "boundmass": "0", "boundinertia": "0", "autolimits": "true",
    })
    option = ET.SubElement(root, "option", {
        "timestep": _num(timestep), "integrator": integrator, "gravity": _vec(robot.gravity),
    })
    ET.SubElement(option, "flag", contact="disable")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", {
        "limited": "false", "actuatorfrclimited": "false", "damping": "0", "stiffness": "0",
        "armature": "0", "frictionloss": "0",
    })
    ET.SubElement(default, "motor", gear="1", ctrllimited="false", forcelimited="false")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", mass="0")


def _add_arm(worldbody: ET.Element, robot: Robot, bodies, armature: np.ndarray,
             body_names: set[str], joint_names: set[str]) -> list[ET.Element]:
    """The arm's bodies, nested as their parents, with their inertials and joints (the
    robot's joints with their armature); the body elements, in the order of `bodies`.
    Adds the names used to body_names and joint_names."""
    elements: list[ET.Element] = []
    for body in bodies:
        parent_element = worldbody if body.parent < 0 else elements[body.parent]
        element = ET.SubElement(parent_element, "body", {
            "name": _unique(body.name, body_names), "pos": _vec(body.pos),
            "quat": _vec(body.quat),
        })
        attributes = {"pos": _vec(body.com), "mass": _num(body.mass)}
        if body.fullinertia is not None:
            attributes["fullinertia"] = _vec(body.fullinertia)
        else:
            attributes.update(quat=_vec(body.iquat), diaginertia=_vec(body.diaginertia))
        ET.SubElement(element, "inertial", attributes)
        if body.joint is not None:
            name, mj_type, axis = body.joint
            joint_names.add(name)
            joint = ET.SubElement(element, "joint", name=name, type=mj_type, axis=_vec(axis))
            if name in robot.joint_names:
                joint.set("armature", _num(armature[robot.joint_names.index(name)]))
        elements.append(element)
    return elements


def _add_payload(parent: ET.Element, robot: Robot, frame_placement, mass: float,
                 inertia: float, body_names: set[str]) -> None:
    """The payload: a body at the payload frame, its centre of mass at the offset in it
    (the inertia is isotropic, so its axes are immaterial), with a site of its name."""
    payload_name = _unique(PAYLOAD_BODY, body_names)
    payload = ET.SubElement(parent, "body", {
        "name": payload_name, "pos": _vec(frame_placement.translation),
        "quat": _vec(_quat_wxyz(frame_placement.rotation)),
    })
    ET.SubElement(payload, "inertial", {
        "pos": _vec(robot.payload_offset), "mass": _num(mass),
        "diaginertia": _vec((inertia,) * 3),
    })
    ET.SubElement(payload, "site", name=payload_name, size="0.01")


def load_mujoco(robot: Robot, mass: float, inertia: float, timestep: float = 1e-4, *,
                urdf_path=None, integrator: str = "implicitfast", armature=None):
    """(mujoco.MjModel, mujoco.MjData) of `build_mjcf(robot, mass, inertia, urdf_path)`,
    with the given timestep, integrator (`implicitfast` by default: see the module) and
    armature."""
    mj = _require_mujoco()
    xml = build_mjcf(robot, mass, inertia, urdf_path, timestep=timestep, integrator=integrator,
                     armature=armature)
    try:
        model = mj.MjModel.from_xml_string(xml)
    except ValueError as error:
        raise ValueError(f"MuJoCo rejected the model of {robot.name!r}: {error}") from None
    data = mj.MjData(model)
    mj.mj_forward(model, data)
    return model, data


def joint_map(robot: Robot, mjmodel) -> np.ndarray:
    """MuJoCo qpos (= qvel) indices of the robot's joints, in `robot.joint_names` order.

    Each must be a 1-DOF MuJoCo joint of the same kind (revolute -> hinge, prismatic ->
    slide) with equal qpos and qvel addresses. So `d.qvel[idx]` is pinocchio's v, and
    `d.qpos[idx]` is pinocchio's q except for unbounded revolute joints (cos, sin in
    pinocchio, an angle in MuJoCo; see `mujoco_qpos`). ValueError otherwise.
    """
    mj = _require_mujoco()
    robot = _check_robot(robot)
    model = robot.pinocchio_model()
    kinds = {"hinge": int(mj.mjtJoint.mjJNT_HINGE), "slide": int(mj.mjtJoint.mjJNT_SLIDE)}
    indices = []
    for name in robot.joint_names:
        jid = mj.mj_name2id(mjmodel, mj.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ValueError(f"the MuJoCo model has no joint {name!r}")
        expected, _ = _joint_kind(model.joints[model.getJointId(name)])
        if int(mjmodel.jnt_type[jid]) != kinds[expected]:
            raise ValueError(
                f"MuJoCo joint {name!r} is {mj.mjtJoint(int(mjmodel.jnt_type[jid])).name}, "
                f"expected a {expected} joint")
        qpos, dof = int(mjmodel.jnt_qposadr[jid]), int(mjmodel.jnt_dofadr[jid])
        if qpos != dof:
            raise ValueError(f"MuJoCo joint {name!r} has qpos index {qpos} != qvel index {dof}")
        indices.append(qpos)
    if len(set(indices)) != len(indices):
        raise ValueError("two robot joints map to the same MuJoCo joint")
    return np.array(indices, dtype=int)


def mujoco_qpos(robot: Robot, q) -> np.ndarray:
    """Pinocchio's configuration q -> MuJoCo joint positions in robot joint order (nv,)."""
    robot = _check_robot(robot)
    model = robot.pinocchio_model()
    q = np.asarray(q, dtype=float)
    if q.shape != (model.nq,):
        raise ValueError(f"q has shape {q.shape}, expected ({model.nq},)")
    out = np.empty(model.nv)
    for joint in model.joints[1:]:
        if joint.nq == 2:  # unbounded revolute: (cos, sin)
            out[joint.idx_v] = math.atan2(q[joint.idx_q + 1], q[joint.idx_q])
        else:
            out[joint.idx_v] = q[joint.idx_q]
    return out


def mass_matrix(mjmodel, mjdata) -> np.ndarray:
    """MuJoCo's dense joint-space mass matrix (after mj_forward or mj_crb).

    MuJoCo 4 dropped `MjData.qM`; its `mj_fullM(m, d, dst)` reads the sparse M itself.
    MuJoCo 3 has `mj_fullM(m, dst, d.qM)`."""
    mj = _require_mujoco()
    dense = np.zeros((mjmodel.nv, mjmodel.nv))
    if hasattr(mjdata, "qM"):
        mj.mj_fullM(mjmodel, dense, mjdata.qM)
    else:
        mj.mj_fullM(mjmodel, mjdata, dense)
    return dense


__all__ = [
    "INTEGRATORS", "PAYLOAD_BODY", "build_mjcf", "joint_map", "load_mujoco", "mass_matrix",
    "mujoco_qpos",
]

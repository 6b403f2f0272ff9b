"""The chassis as one rigid body: locking joints, re-rooting at its centre of mass, sub-models.

A real robot's URDF spreads the chassis over links (a massless ``base_footprint`` root, the
body, four wheels): Pinocchio composes them when the joints between them are locked
(``pinocchio.buildReducedModel``), giving the free-flyer body's mass, centre of mass ``c`` and
inertia in the root link's frame. :func:`reroot_at_com` then moves the free flyer's frame to
``c`` (frame B: the chassis centre of mass, the root link's axes): every placement on the
free-flyer body shifts by ``-c`` and the body's inertia gets lever 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

__all__ = ["lock_joints", "reroot_at_com", "submodel"]


def lock_joints(model: pin.Model, visual: pin.GeometryModel, names: Sequence[str],
                q: np.ndarray) -> tuple[pin.Model, pin.GeometryModel]:
    """``model`` with the joints ``names`` fixed at their ``q`` values (their bodies merged)."""
    if not names:
        return model, visual
    ids = [model.getJointId(n) for n in names]
    reduced, geometry = pin.buildReducedModel(model, visual, ids, q)
    reduced.name = model.name
    return reduced, geometry


def reroot_at_com(model: pin.Model, visual: pin.GeometryModel
                  ) -> tuple[pin.Model, pin.GeometryModel, np.ndarray]:
    """Move the free flyer's frame to the centre of mass of its body (joint 1).

    Returns copies of the model and geometry, and the shift ``c`` [m]: the old frame's origin
    is at ``-c`` in the new one. Joint placements of the body's children, its frames (but its
    own joint frame) and its geometry placements move by ``-c``; its inertia keeps its mass
    and rotational inertia with lever 0.
    """
    model = pin.Model(model)
    visual = visual.copy()
    inertia = model.inertias[1]
    c = np.array(inertia.lever, dtype=float)
    model.inertias[1] = pin.Inertia(inertia.mass, np.zeros(3), inertia.inertia)
    for j in range(2, model.njoints):
        if model.parents[j] == 1:
            placement = model.jointPlacements[j]
            model.jointPlacements[j] = pin.SE3(placement.rotation, placement.translation - c)
    for i, frame in enumerate(model.frames):
        if frame.parentJoint == 1 and frame.type != pin.FrameType.JOINT:
            placement = frame.placement
            model.frames[i].placement = pin.SE3(placement.rotation, placement.translation - c)
    for geometry in visual.geometryObjects:
        if geometry.parentJoint == 1:
            placement = geometry.placement
            geometry.placement = pin.SE3(placement.rotation, placement.translation - c)
    return model, visual, c


def submodel(model: pin.Model, joints: Sequence[int], anchor: int = 0,
             root: pin.SE3 | None = None, visual: pin.GeometryModel | None = None,
             name: str | None = None) -> tuple[pin.Model, pin.GeometryModel]:
    """The joints ``joints`` of ``model`` (their bodies, frames and geometry) as a model.

    ``joints`` must be closed under "parent" except for ``anchor``, whose children hang on the
    new model's universe at ``root.inverse() * placement`` (``root``: the new universe's pose
    in ``anchor``'s frame; identity by default). ``anchor = 0`` keeps the tree as it is.
    """
    root = pin.SE3.Identity() if root is None else root
    kept = sorted(int(j) for j in joints)
    out = pin.Model()
    out.name = model.name if name is None else name
    out.gravity = model.gravity
    ids = {anchor: 0}
    for j in kept:
        parent = int(model.parents[j])
        if parent not in ids:
            raise ValueError(f"joint {model.names[j]} has its parent outside the sub-model")
        placement = model.jointPlacements[j]
        if parent == anchor:
            placement = root.actInv(placement)
        ids[j] = out.addJoint(ids[parent], model.joints[j], placement, model.names[j])
        out.appendBodyToJoint(ids[j], model.inertias[j], pin.SE3.Identity())
    vectors_q = ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin")
    vectors_v = ("lowerVelocityLimit", "upperVelocityLimit", "lowerEffortLimit",
                 "upperEffortLimit", "lowerDryFrictionLimit", "upperDryFrictionLimit",
                 "armature", "damping", "rotorInertia", "rotorGearRatio")
    vectors_q = tuple(n for n in vectors_q if hasattr(model, n))
    vectors_v = tuple(n for n in vectors_v if hasattr(model, n))
    values = {name: np.array(getattr(out, name), dtype=float) for name in vectors_q + vectors_v}
    for j in kept:
        src, dst = model.joints[j], out.joints[ids[j]]
        for name in vectors_q:
            values[name][dst.idx_q:dst.idx_q + dst.nq] = getattr(model, name)[
                src.idx_q:src.idx_q + src.nq]
        for name in vectors_v:
            values[name][dst.idx_v:dst.idx_v + dst.nv] = getattr(model, name)[
                src.idx_v:src.idx_v + src.nv]
    for name, value in values.items():
        setattr(out, name, value)
    frames = {0: 0}
    for i, frame in enumerate(model.frames):
        if i == 0 or frame.parentJoint not in ids or (frame.parentJoint == anchor != 0):
            continue
        placement = frame.placement
        if frame.parentJoint == anchor:
            placement = root.actInv(placement)
        copy = pin.Frame(frame.name, ids[frame.parentJoint], frames.get(frame.parentFrame, 0),
                         placement, frame.type, frame.inertia)
        frames[i] = out.addFrame(copy, False)
    geometry = pin.GeometryModel()
    for g in visual.geometryObjects if visual is not None else ():
        if g.parentJoint in ids and g.parentFrame in frames and not (g.parentJoint == anchor != 0):
            copy = g.copy()
            copy.parentJoint = ids[g.parentJoint]
            copy.parentFrame = frames[g.parentFrame]
            geometry.addGeometryObject(copy)
    return out, geometry

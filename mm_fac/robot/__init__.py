"""The robot: descriptions and URDFs -> Pinocchio, chassis, wheels, drive, arm, locked arms.

Modules: :mod:`~mm_fac.robot.description` (the robot description TOML and the shipped names),
:mod:`~mm_fac.robot.urdf` (URDF files and their tree), :mod:`~mm_fac.robot.parts` (wheels,
casters, arm chain and held joints found in a URDF), :mod:`~mm_fac.robot.composition` (the
chassis composed and re-rooted at its centre of mass), :mod:`~mm_fac.robot.wheels`,
:mod:`~mm_fac.robot.drive`, :mod:`~mm_fac.robot.model` (:class:`~mm_fac.robot.model.Robot`,
:func:`~mm_fac.robot.model.load_robot`).
"""

"""The numerical core: pure numpy / scipy / pinocchio / coal / trimesh / clarabel, no web imports.

What it offers, one line a module or package (import them directly; this file imports nothing):
- defaults      μ, λ, gravity, method, contact band, tolerances: the one place for defaults and constants
- errors        the exception types, each with the API error code it maps to
- urdf          safe URDF reading -> plain records + a sanitised XML for Pinocchio
- hand/         HandModel (model), load_hand (build), finger inference (fingers)
- plausibility  flags for implausible values of a hand file (placeholder limits, inertias, mimic ranges)
- closing       which way each actuated joint closes the hand
- kinematics    forward kinematics, Jacobians in actuated coordinates, fingertip IK
- statics       tau = J^T F and its inverse, fingertip force maps
- dynamics      gravity torques, inverse / forward dynamics with couplings, STEP profiles
- geometry      coal primitives, meshes and convex hulls
- rotations     quaternions (w, x, y, z) <-> rotation matrices, the one conversion
- objects       graspable objects: primitives, meshes, presets
- contact       hand <-> object contacts, closing the fingers until they touch
- placement     where to put an object in a hand without a preset for it
- presets       a hand's grasp presets (hand.toml's [[grasp_presets]])
- grasp         contact frames, grasp matrix, hand Jacobian, friction cones
- gfo/          grasp force optimisation: the problem, document 000's iterative method, the clarabel SOCP,
                the diagnosis of infeasible plans
- quality/      force closure, the epsilon metric (compiled _epa.c), maximum payload, least friction
- plan          the one pipeline: kinematics -> contacts -> forces -> quality -> GraspPlan
- report        the plain-text summary of a hand that `handbench check` prints
"""

# yaml-language-server: $schema=../schemas/skill.schema.json
#
# The lever skill on a heat cost allocator fixed to an inclined surface (the seed's Fig. 7). The
# primitives are those of lever.yaml, number for number: goals are written in the housing frame,
# whose pose the backend supplies (as perception would), so only the workpiece changes. The
# housing frame has its origin on the lid's hinge axis: the hook enters the gap under the lid's
# front edge and pries it open along an arc about the hinge, in two strokes of the arc.
skill: lever_inclined
version: 1.0.0
description: The lever skill, unchanged, on a heat cost allocator mounted on an inclined surface.
robot: panda

tool:
  name: lever_hook
  tip: [0.0, 0.0, 0.18]           # hook tip in the flange frame [m]
  mass: 0.25                      # [kg]

task_frame:
  name: housing
  description: Origin on the lid's hinge axis, x from the hinge towards the lid's front edge,
    y along the hinge, z out of the housing.

params:
  face_front: [0.092, 0.0, -0.012]  # 30 mm in front of the housing's face, 8 mm below the lid [m]
  nose_down_in: [0.382683, 0.0, -0.92388, 0.0]  # pointing down and in, 45° from the front
  face_probe: [0.046, 0.0, -0.012]  # P1 aims 12 mm into the housing: stops on its face [m]
  # then 1 mm back off the face and up under the lid: far enough to find it open by up to 35°
  # (after a contact loss the lid may have stayed open) [m]
  under_lid: [0.001, 0.0, 0.045]
  to_arc_mid: [-0.0014, 0.0, 0.0216]  # from the hook under the lid to the lid at ~20° [m]
  to_arc_end: [-0.0086, 0.0, 0.0199]  # from there to the lid at ~40° [m]
  lift_force: 6.0                   # force the hook lifts the lid with [N]

gains:
  stiffness: {translation: [1500, 1500, 1500], rotation: 50}
  damping: {ratio: 1.0}
  force_pid: {kp: 0.3, ki: 3.0}
  delta_frc: 0.008

# The hook finds the gap by touch, not from the perceived pose alone (perception may be off by
# millimetres, as much as the gap's clearance): it touches the housing's front face below the
# lid (x), backs off 1 mm and rises along the face until the lid's underside stops it (z). The
# pry and the opening are offsets from where the hook met the lid, so they follow the lid as
# it is, not as it was perceived.
primitives:
  - id: align
    kind: establish_contact
    description: Bring the lever's nose in front of the housing's face below the lid, clear of
      it, pointing in (where it starts, and where it goes back to after a contact loss).
    motion:
      goal:
        position: $face_front
        orientation: $nose_down_in
      duration: 1.0
    transitions:
      - {when: arrived, position_tolerance: 0.005, orientation_tolerance: 0.1}

  - id: touch_face
    kind: establish_contact
    description: Move in until the nose touches the housing's front face.
    motion:
      goal:
        position: $face_probe
        orientation: $nose_down_in
      duration: 3.0
    approach: {speed: 0.005, distance: 0.04}
    transitions:
      # above the wrench estimate's bias (about 1 N) and noise, in any direction
      - {when: force_above, threshold: 2.5, axis: [-1, 0, 0]}
      - {when: arrived, then: fail}

  - id: hook
    kind: establish_contact
    description: Back off the face by 1 mm and rise until the lid's underside stops the nose.
    motion:
      offset: {translation: $under_lid, frame: task}
      duration: 2.0
    approach: {speed: 0.005, distance: 0.045}   # the whole rise slowed: the lid may be anywhere
    transitions:
      - {when: force_above, threshold: 2.5, axis: [0, 0, 1]}   # below the snap's ~3 N
      # risen all the way without meeting the snap: a lid already open (after a contact loss)
      # rides on the hook with its weight alone; pry it on from there
      - {when: arrived, position_tolerance: 0.005, orientation_tolerance: 0.1}
      - {when: timeout, after: 14.0, then: fail}

  - id: pry
    kind: apply_force
    description: Break the snap fit, lifting the edge along the arc about the hinge.
    motion:
      offset: {translation: $to_arc_mid, frame: task}
      duration: 3.0
    force:
      wrench: [0, 0, $lift_force, 0, 0, 0]
      frame: task
    transitions:
      - {when: success}                 # the lid already open (a retry after a loss)
      - {when: completed}
      # the light lid, once the snap gives, is carried with a fraction of a newton; where the
      # hinge's friction holds it still the hook can part from it for tens of ms: not a loss
      - {when: contact_lost, force_below: 0.1, min_duration: 0.15, then: align, resume: goal}

  - id: open
    kind: apply_force
    description: Carry the lid further open along the arc.
    motion:
      offset: {translation: $to_arc_end, frame: task}
      duration: 3.0
    force:
      wrench: [0, 0, $lift_force, 0, 0, 0]
      frame: task
    transitions:
      - {when: success}
      - {when: completed}
      - {when: contact_lost, force_below: 0.1, min_duration: 0.15, then: align, resume: goal}

  - id: withdraw
    kind: break_contact
    description: Pull the hook out, away from the housing.
    motion:
      offset: {translation: [0.03, 0.0, 0.03], frame: task}
      duration: 2.0
    transitions:
      - {when: arrived, position_tolerance: 0.008, orientation_tolerance: 0.1}

limits:
  max_contact_force: 18.0
  max_tool_speed: 0.1
  workspace: {min: [-0.05, -0.08, -0.02], max: [0.15, 0.08, 0.3]}
  timeout: 40.0

# Sensed: the height the hook lifted the lid's edge to, the tip's z in the housing frame (origin
# on the hinge axis), counted while in contact. The hook's nose sits under the lid's underside,
# about 7 mm below the hinge axis's plane (the gap), at x ≈ 0.059-0.062 m from the hinge; a lid
# opened by θ has its underside there at z = x tan θ − 0.007 / cos θ: 27 mm means θ ≥ 0.51 rad
# at x = 0.062 and 0.53 rad at 0.059 (29-30 deg). The frame's origin is where perception put it,
# up to 3 mm off: 30 mm sensed is at least 27 mm true. (The hook is carried to about 34.5 mm
# above where it met the lid's underside, from where the touch found it, so it gets there.)
success:
  kind: displacement
  axis: [0, 0, 1]
  at_least: 0.030                   # [m]
  from: origin
  in_contact: true

simulation:
  scene: lever
  settings: {inclination_deg: 30.0, snap_torque_nm: 0.2}
  check: {metric: lid_angle, at_least: 0.5}   # about 29 deg [rad]: what 27 mm lifts it to

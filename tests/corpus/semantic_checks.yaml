# yaml-language-server: $schema=../schemas/skill.schema.json
#
# Unscrew a screw with a bit: press it with about 5 N (the seed's Fig. 4), turn, lift and turn
# back, press again. Joint 7 of the Panda spans only ±2.9 rad, so a screw comes out over several
# strokes; the block P1-P2-P3 repeats until the screw has turned out.
skill: unscrew
version: 1.0.0
description: Remove a screw in repeated strokes of press, turn, lift and turn back.
robot: panda

tool:
  name: screwdriver
  tip: [0.0, 0.0, 0.16]           # bit tip in the flange frame [m]
  mass: 0.35                      # [kg]

task_frame:
  name: screw_head
  description: Origin at the centre of the screw head, z along the screw axis out of the part.

params:                           # θ, the parameter server (Alg. 1, eq. 19)
  press_force:
    value: 25.0
    unit: N
    description: Axial force the bit presses the screw with while turning (f_d).
  stroke_angle:
    value: 2.6
    unit: rad
    description: Rotation per stroke about the screw axis, counter-clockwise seen from above.
  contact_depth:
    value: -0.003
    unit: m
    description: P1 aims this far below the head, so it always comes into contact.
  spare:
    value: 1.0
  turns_to_remove:
    value: 3.0
    unit: turns
    description: Turns after which the screw is out of its thread.

gains:
  stiffness: {translation: [1000, 1000, 800], rotation: 40}
  damping: {ratio: 1.0}
  force_pid: {kp: 0.5, ki: 5.0}
  delta_frc: 0.005

primitives:
  - id: engage
    kind: establish_contact
    description: Bring the bit onto the screw head, pointing down, until it touches.
    motion:
      goal:
        position: [0.0, 0.0, $contact_depth]
        orientation: [0.0, 1.0, 0.5, 0.0]
      duration: 2.5
    transitions:
      - {when: force_above, threshold: 16.0}
      - {when: timeout, after: 8.0, then: fail}

  - id: turn
    kind: apply_force
    description: Turn the screw out while pressing it with f_d.
    motion:
      offset:
        rotation: {axis: [0, 0, 1], angle: $stroke_angle}
        frame: task
      duration: 5.0
    force:
      wrench: [0, 0, -$press_force, 0, 0, 0]   # the bit pushes into the screw
      frame: task
    transitions:
      - {when: success}                 # the screw is out: stop turning
      - {when: completed}
      - {when: contact_lost, then: release}

  - id: release
    kind: break_contact
    description: Lift the bit off the head and turn back for the next stroke.
    motion:
      offset:
        translation: [0.0, 0.0, 0.01]
        rotation: {axis: [0, 0, 1], angle: -$stroke_angle}
        frame: task
      duration: 0.5

repeat:
  first: engage
  last: release
  max_count: 12

limits:
  max_contact_force: 15.0
  max_tool_speed: 0.1
  max_tool_angular_speed: 1.5
  workspace: {min: [-0.05, -0.05, -0.01], max: [0.05, 0.05, 0.3]}
  timeout: 180.0

success:
  {kind: displacement, axis: [0, 0, 1], at_least: 0.00148,
   from: first_contact, in_contact: true}

simulation:
  scene: unscrew
  settings: {pitch_mm: 0.5, turns_required: 3.0, inclination_deg: 0.0}
  check: {metric: screw_turns, at_least: $turns_to_remove}

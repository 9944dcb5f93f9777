# yaml-language-server: $schema=../schemas/skill.schema.json
#
# Cut along a line: touch the material with the blade, then draw it along the cut while the
# virtual stiffness of eq. 8 presses it in. The material yields only above a threshold force, so
# the depth grows only while the blade presses hard enough; passes repeat until the depth is cut.
skill: cut
version: 1.0.0
description: Cut a groove of a given depth along a line with a blade.
robot: panda

tool:
  name: blade
  tip: [0.0, 0.0, 0.2]            # blade edge in the flange frame [m]
  mass: 0.3                       # [kg]

task_frame:
  name: cut_line
  description: Origin at the start of the cut on the material's surface, x along the cut,
    z out of the material.

params:
  cut_length: [0.05, 0.0, 0.0]      # one pass along the cut [m]
  press_stiffness: [0.0, 0.0, 1000.0]   # Ω of eq. 8 [N/m]
  zero_force_point: [0.0, 0.0, -0.009]  # x_zf of eq. 8 [m]: 9 N at the surface
  depth: 0.003                      # depth to cut [m]

gains:
  stiffness: {translation: [1500, 1500, 1000], rotation: 60}
  damping: {ratio: 1.0}
  force_pid: {kp: 0.5, ki: 5.0}
  delta_frc: 0.01

primitives:
  - id: touch
    kind: establish_contact
    description: Lower the blade onto the start of the line until it touches.
    motion:
      goal:
        position: [0.0, 0.0, -0.002]
        orientation: [0.0, 1.0, 0.0, 0.0]   # blade pointing down
      duration: 3.0
    transitions:
      - {when: force_above, threshold: 2.0}
      - {when: timeout, after: 10.0, then: fail}

  - id: lift
    kind: break_contact
    description: Lift the blade out of the groove.
    motion:
      offset: {translation: [0.0, 0.0, 0.02], frame: task}
      duration: 2.0

  - id: draw
    kind: apply_force
    description: Draw the blade along the cut, pressed in by f = Ω(x_zf − x).
    motion:
      offset: {translation: $cut_length, frame: task}
      duration: 8.0
    force:
      stiffness: $press_stiffness
      zero_force_position: $zero_force_point
    transitions:
      - {when: success}
      - {when: completed}

repeat:
  max_count: 4

limits:
  max_contact_force: 15.0
  max_tool_speed: 0.05
  workspace: {min: [-0.02, -0.03, -0.02], max: [0.08, 0.03, 0.2]}
  timeout: 80.0

success:
  {kind: displacement, axis: [0, 0, 1], at_least: 0.00148,
   from: first_contact, in_contact: true}

simulation:
  scene: cut
  settings: {material_threshold_n: 5.0, inclination_deg: 0.0}
  check: {metric: cut_depth, at_least: $depth}

# yaml-language-server: $schema=../schemas/skill.schema.json
#
# Cut along a line: touch the material with the blade, then draw it along the cut while the
# virtual stiffness of eq. 8, evaluated at the measured blade position, presses it in. The law is
# steep and bounded (max_force): the blade presses with 12.5 N until it has gone in to where
# Ω (x_zf − x) falls to what the material holds, 5.6 mm − T_eff / Ω deep (about 3–5 mm for
# material thresholds of 3–10 N), and stays there as it is drawn: the depth is the force law's,
# and the force controller tracks f_d throughout (ρ_frc stays near 1: the plan ends at x_zf,
# below the blade). One pass cuts the whole line; material that holds more than 12.5 N is not
# cut (the press never exceeds it).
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
  line_end: [0.05, 0.0, -0.0064]    # the blade axis at the line's end, near x_zf [m]
  press_stiffness: [0.0, 0.0, 5000.0]   # Ω of eq. 8 [N/m]: 5 N per mm
  # x_zf of eq. 8 from where the blade first touched (its edge then on the surface, the blade's
  # axis about 1 mm above it) [m]: the edge about 7.4 mm in. The depth the law holds is measured in
  # the perceived frame: a frame tilted by 2° (perception's error) turns a 50 mm line 1.75 mm
  # deeper at one end and shallower at the other, so the law aims 1.8 mm deeper than `depth`
  # (the groove is 4.8-5 mm deep at the touch, at least 3 mm everywhere along the line)
  zero_force_point: [0.0, 0.0, -0.0074]
  press_force: 12.5                 # the most the law presses with (max_force) [N]
  depth: 0.003                      # depth to cut [m]

gains:
  stiffness: {translation: [1500, 1500, 1000], rotation: 60}
  damping: {ratio: 1.0}
  force_pid: {kp: 0.5, ki: 5.0}
  delta_frc: 0.002

primitives:
  - id: touch
    kind: establish_contact
    description: Lower the blade onto the start of the line until it touches.
    motion:
      goal:
        position: [0.0, 0.0, -0.010]   # past the surface: contact ends it
        orientation: [0.0, 1.0, 0.0, 0.0]   # blade pointing down
      duration: 3.0
    # slowed over the last 18 mm, from 8 mm above the perceived surface: the material may be up
    # to 3 mm higher than perceived
    approach: {speed: 0.005, distance: 0.018}
    transitions:
      # above the wrench estimate's bias (about 1 N) and noise; the magnitude, so that the
      # repeated touch after a contact loss also counts the groove's wall ahead of the blade
      - {when: force_above, threshold: 2.0}
      - {when: timeout, after: 10.0, then: fail}

  - id: draw
    kind: apply_force
    description: Draw the blade along the cut, pressed in by f = Ω(x_zf − x), at most press_force.
    motion:
      goal:
        position: $line_end
        orientation: [0.0, 1.0, 0.0, 0.0]
      duration: 20.0                # 4.7 mm/s at most: faster, the drawn blade's force ripples
    gains:
      # z compliant (the force law holds the depth); δ_frc wide, so that ρ_frc stays near 1
      # while the blade, in at once, is ahead of the plan that descends to x_zf over the draw
      stiffness: {translation: [1500, 1500, 200], rotation: 60}
      delta_frc: 0.05
    force:
      stiffness: $press_stiffness
      zero_force_position: $zero_force_point
      zero_force_from: first_contact   # the surface as touched, not as perceived
      max_force: $press_force
    transitions:
      - {when: success}
      - {when: completed}

  - id: lift
    kind: break_contact
    description: Lift the blade out of the groove and back over the start of the line.
    motion:
      goal:
        position: [0.0, 0.0, 0.02]
        orientation: [0.0, 1.0, 0.0, 0.0]
      duration: 3.0
    transitions:
      # within 8 mm: the impedance holds the tip short of its goal by the forces it does not
      # model (gravity error, joint friction)
      - {when: arrived, position_tolerance: 0.008, orientation_tolerance: 0.05}

repeat:
  max_count: 1                      # one pass: a second presses with the same law to the same depth

limits:
  max_contact_force: 15.0
  max_tool_speed: 0.05
  workspace: {min: [-0.02, -0.03, -0.02], max: [0.08, 0.03, 0.2]}
  timeout: 80.0

# Sensed: the blade's depth, its descent along −z from where it first touched the material
# (its edge then on the surface), counted in contact, at every millimetre of the tip's path
# from 8 to 42 mm along the line. The straight edge reaches 8 mm to either side of the tip
# (EDGE_LENGTH_M 16 mm in tactile_dsl/sim/scenes/cut.py), so every point of the line's 50 mm
# (line_length_mm) is under the edge at the depth of some tip position in 8-42 mm.
success:
  kind: displacement
  axis: [0, 0, -1]
  at_least: $depth
  from: first_contact
  in_contact: true
  min_force: 3.0                    # [N]: pressed (12.5 N), not a 1 N wrench bias in the air
  over: {axis: [1, 0, 0], from: 0.008, to: 0.042, bin: 0.001}

simulation:
  scene: cut
  settings: {material_threshold_n: 5.0, inclination_deg: 0.0}
  check: {metric: cut_depth, at_least: $depth}   # the least depth along the whole line

# yaml-language-server: $schema=../schemas/skill.schema.json
#
# Press a plate with a ball-ended probe: touch it, hold a constant normal force for five
# seconds in place, lift off. The plate is the `surface` scene's, a spring-mounted plate whose
# stiffness, damping and friction are settings. No success criterion yet: the skill succeeds
# when its primitives complete; the summary's force tracking reports the force held, measured
# and true. The press holds still: drawing the probe along the plate while pressing (a wiping
# or polishing pass) stick-slips in the simulated contact (docs/notes/surface.md), which a
# wipe skill has to solve first.
skill: press
version: 1.0.0
description: Press a plate with a constant normal force for five seconds.
robot: panda

tool:
  name: ball_probe
  tip: [0.0, 0.0, 0.16]           # centre of the probe's 5 mm ball in the flange frame [m]
  mass: 0.35                      # [kg]

task_frame:
  name: plate_top
  description: Origin on the plate's top surface, z out of the plate.

params:                           # θ, the parameter server (Alg. 1, eq. 19)
  press_force:
    value: 10.0
    unit: N
    description: Normal force the probe presses the plate with (f_d).
  touch_point:
    value: [0.0, 0.0, -0.003]
    unit: m
    description: P1's goal for the ball's centre, its bottom 8 mm into the plate (the ball's
      radius is 5 mm), so that the approach ends in contact with the plate perceived up to a
      few millimetres off.
  lift:
    value: [0.0, 0.0, 0.015]
    unit: m
    description: How far P3 lifts the probe off the plate.

gains:
  stiffness: {translation: [1000, 1000, 800], rotation: 40}
  damping: {ratio: 1.0}
  force_pid: {kp: 0.5, ki: 5.0}
  delta_frc: 0.005

primitives:
  - id: touch
    kind: establish_contact
    description: Bring the probe down onto the plate (guarded approach) until it touches.
    motion:
      goal:
        position: $touch_point
        orientation: [0.0, 1.0, 0.0, 0.0]
      duration: 2.0
    transitions:
      # along the press, above the wrench estimate's bias (about 1 N) and noise
      - {when: force_above, threshold: 2.0, axis: [0, 0, -1]}
      - {when: timeout, after: 10.0, then: fail}

  - id: press
    kind: apply_force
    description: Press with f_d along the plate's normal, the probe held where it touched.
    motion:
      offset: {translation: [0.0, 0.0, 0.0]}
      duration: 5.0
    force:
      wrench: [0, 0, -$press_force, 0, 0, 0]   # into the plate
      frame: task
    transitions:
      - {when: completed}
      - {when: contact_lost, then: touch, force_below: 1.0, min_duration: 0.02}

  - id: lift
    kind: break_contact
    description: Lift the probe off the plate.
    motion:
      offset: {translation: $lift}
      duration: 1.5
    transitions:
      # joint friction (a real arm's, the realistic plant's) holds the arm a few millimetres
      # and a few degrees short of its set point; 15 mm up, the probe is clear either way
      - {when: arrived, position_tolerance: 0.005, orientation_tolerance: 0.1}

limits:
  max_contact_force: 15.0
  max_tool_speed: 0.1
  max_tool_angular_speed: 1.5
  workspace: {min: [-0.05, -0.05, -0.01], max: [0.05, 0.05, 0.1]}
  timeout: 30.0

# Sensed: the measured force into the plate (the robot's own wrench estimate) held within 10 % of
# f_d for 2 s without a break. The scene's true contact force is reported beside it
# (true_force_tracking); the surface scene has no ground-truth success metric to check.
success:
  kind: force_held
  axis: [0, 0, -1]
  at_least: 10.0                    # [N]: with a tolerance, the band's centre (f_d)
  tolerance: 1.0                    # [N]: |f − 10 N| ≤ 1 N, 9-11 N
  duration: 2.0                     # [s]

simulation:
  scene: surface
  settings: {stiffness_n_m: 10000.0, damping_ns_m: 60.0, friction_coefficient: 0.5}

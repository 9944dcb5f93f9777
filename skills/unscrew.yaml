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
    value: 5.0
    unit: N
    description: Axial force the bit presses the screw with while turning (f_d).
  bit_turned:
    value: [0.0, 0.825336, 0.564642, 0.0]
    description: The bit at the end of a stroke, 2.4 rad counter-clockwise (seen from above) from
      bit_orientation about the screw axis (w, x, y, z).
  contact_depth:
    value: -0.004
    unit: m
    description: P1 aims this far below the head, so it always comes into contact.
  bit_orientation:
    value: [0.0, 0.825336, -0.564642, 0.0]
    description: The bit pointing down the screw axis, turned 1.2 rad clockwise so that joint 7
      has room for a counter-clockwise stroke (w, x, y, z).
  hover_height:
    value: 0.012
    unit: m
    description: Height above the head the bit lifts to between strokes.
  rise_to_remove:
    value: 0.00148
    unit: m
    description: How far the screw's head rises under the bit before it counts as out (see
      success below).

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
        orientation: $bit_orientation
      duration: 4.0
    transitions:
      - {when: force_above, threshold: 2.0}
      - {when: timeout, after: 8.0, then: fail}

  - id: turn
    kind: apply_force
    description: Turn the screw out while pressing it with f_d, to the end of the stroke (an
      absolute orientation, so a stroke interrupted by a contact loss finishes only what is left).
    motion:
      goal:
        orientation: $bit_turned
      duration: 5.0
    force:
      wrench: [0, 0, -$press_force, 0, 0, 0]   # the bit pushes into the screw
      frame: task
    transitions:
      # no `success` here: the stroke in which the rise is sensed turns on to its end, which
      # takes the screw out of the last 0.025 turns of its thread
      - {when: completed}
      - {when: contact_lost, then: engage, force_below: 1.0, min_duration: 0.02}

  - id: release
    kind: break_contact
    description: Lift the bit off the head and turn it back to its start for the next stroke.
    motion:
      goal:
        position: [0.0, 0.0, $hover_height]
        orientation: $bit_orientation
      duration: 4.0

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

# Sensed: the screw rises with its thread, pitch × turns (0.5 mm × 3 = 1.5 mm when the thread
# runs out), and the bit rides on its head: the tip's rise along the task z axis, counted from
# the first contact and only while in contact (the bit lifted between strokes does not count).
# The bit presses about 8 µm into the head at 5 N, less at the first contact, so the sensed rise
# reads low by that, never high: it holds at a true rise of 1.488 mm or more (2.975 turns), and
# the head, loose, stops at 1.5 mm, where the bit reads 1.492 mm: 1.48 mm leaves 12 µm for the
# sensing's errors.
success:
  kind: displacement
  axis: [0, 0, 1]
  at_least: $rise_to_remove
  from: first_contact
  in_contact: true
  min_force: 3.0                    # [N]: pressed (at 5 N), not a 1 N wrench bias in the air

simulation:
  scene: unscrew
  settings: {pitch_mm: 0.5, turns_required: 3.0, inclination_deg: 0.0}
  # the ground truth the sensing is checked against: 1.48 mm / 0.5 mm per turn = 2.96 turns
  check: {metric: screw_turns, at_least: 2.96}

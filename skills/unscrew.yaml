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
    value: -0.010
    unit: m
    description: P1 aims this far below the head, so that it comes into contact even where the
      head is perceived up to a few mm too high (the guarded approach slows the last 18 mm).
  bit_orientation:
    value: [0.0, 0.825336, -0.564642, 0.0]
    description: The bit pointing down the screw axis, turned 1.2 rad clockwise so that joint 7
      has room for a counter-clockwise stroke (w, x, y, z).
  hover_height:
    value: 0.012
    unit: m
    description: Height above the head the bit lifts to between strokes.
  rise_to_remove:
    value: 0.00135
    unit: m
    description: How far the screw's head rises under the bit before the last two strokes turn
      it out (see success below).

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
    # slowed from 18 mm before the goal, 8 mm above the perceived head: the head may be up to
    # 3 mm higher than perceived, and the tip runs a few mm ahead of its command on the way down
    # (the controller's model of the arm and tool is a few per cent off)
    approach: {speed: 0.005, distance: 0.018}
    transitions:
      # along the press, above the wrench estimate's bias (about 1 N) and noise
      - {when: force_above, threshold: 2.0, axis: [0, 0, -1]}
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
    transitions:
      # arrived within 8 mm: the impedance (800 N/m along z) holds the tip short of its goal by
      # what it does not model (the plant's gravity error, joint friction: a few N, mm), and the
      # next stroke starts from wherever this one ended
      - {when: arrived, position_tolerance: 0.008, orientation_tolerance: 0.05}


# The block repeats until the rise is sensed, then twice more: the sensed rise may run ahead of
# the true one by up to about 0.1 mm or lag it (the bit wanders across a head whose axis is
# perceived a degree or two off), so the block stops up to half a turn short of the thread's
# end, and each stroke turns the screw about 0.29 turn (of its 0.38: the bit slips); a loose
# screw turns freely under the strokes after.
repeat:
  first: engage
  last: release
  max_count: 12
  after_success: 2

limits:
  max_contact_force: 15.0
  max_tool_speed: 0.1
  max_tool_angular_speed: 1.5
  workspace: {min: [-0.05, -0.05, -0.01], max: [0.05, 0.05, 0.3]}
  timeout: 200.0                 # [s]: 12 strokes and the last two, with their guarded approaches

# Sensed: the screw rises with its thread, pitch × turns (0.5 mm × 3 = 1.5 mm when the thread
# runs out), and the bit rides on its head: the tip's rise along the task z axis, counted from
# the first contact and only while pressed (the bit lifted between strokes does not count).
# Measured in the perceived task frame, the rise reads within about ±0.1 mm of the true one
# (the bit wanders a mm or two across the head, whose axis may be perceived 2° off; it presses
# about 8 µm into the head): 1.35 mm is sensed while the true rise is 1.25-1.5 mm (2.5-3
# turns), and the last two strokes' 0.58 turn take the screw past its 3 turns; 1.35 mm is also
# 0.15 mm short of the thread's end, so a rise read up to 0.15 mm low is still sensed.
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
  # the ground truth the sensing is checked against: the thread has run out (3 turns)
  check: {metric: screw_turns, at_least: 3.0}

# A second teleoperated demonstration of unscrewing (the seed's §4.2), slower onto the head and
# pressing harder than unscrew.operator.yaml (for `tskill teach` from several demonstrations): the operator steers the
# impedance-controlled Panda with a haptic device used as a velocity joystick. Velocities are in
# the task frame (origin at the screw head's centre, z out of the part) [m/s, rad/s].
#
#   tskill record --scene unscrew --operator demos/unscrew-2.operator.yaml --out runs/demo-unscrew-2
operator: scripted
description: Unscrew in strokes of press, turn, lift and turn back, until the screw is loose.

tool:
  name: screwdriver
  tip: [0.0, 0.0, 0.16]
  mass: 0.35

gains:
  stiffness: {translation: [1000, 1000, 800], rotation: 40}
  damping: {ratio: 1.0}

simulation:
  scene: unscrew
  settings: {pitch_mm: 0.5, turns_required: 3.0}

commands:
  - {duration: 2.5, linear: [0, 0, -0.0148], note: down to just above the head (4 cm)}
  - {linear: [0, 0, -0.003], until: {force_above: 6.0}, max_duration: 5.0,
     note: press on until the bit pushes with 6 N}
  - repeat: 10
    commands:
      - {duration: 5.0, angular: [0, 0, 0.48], note: turn 2.4 rad counter-clockwise}
      - {linear: [0, 0, 0.004], until: {force_below: 0.3}, max_duration: 4.0,
         note: ease off until the bit lifts off}
      - {duration: 4.0, linear: [0, 0, 0.003], angular: [0, 0, -0.6],
         note: lift 12 mm and turn the bit back}
      - {duration: 1.6, linear: [0, 0, -0.006], note: back down to just above the head}
      - {linear: [0, 0, -0.003], until: {force_above: 6.0}, max_duration: 5.0,
         note: press again with 6 N}
  - {linear: [0, 0, 0.004], until: {force_below: 0.3}, max_duration: 4.0}
  - {duration: 3.0, linear: [0, 0, 0.005], note: lift clear}

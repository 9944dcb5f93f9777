# A second teleoperated demonstration of cutting a groove along a line, slower onto the
# material and pressing the set point further in than cut.operator.yaml: the operator steers the
# impedance-controlled Panda with a haptic device used as a velocity joystick. Velocities are in
# the task frame (origin at the start of the cut on the material's surface, x along the cut, z out
# of the material) [m/s, rad/s]. The blade starts 30 mm above the start of the line, pointing down.
#
#   tskill record --scene cut --operator demos/cut-2.operator.yaml --out runs/demo-cut-2
#
# The material yields only above 5 N: the operator presses the set point about 11 mm below the
# surface (about 11 N on the untouched material), then draws the blade along at 5 mm/s (faster,
# the drawn blade's force ripples) while the groove deepens until the press has fallen to what
# the material holds.
operator: scripted
description: Touch the material with the blade, press it in, draw it 50 mm along the line, lift.

tool:
  name: blade
  tip: [0.0, 0.0, 0.2]
  mass: 0.3

gains:
  stiffness: {translation: [1500, 1500, 1000], rotation: 60}
  damping: {ratio: 1.0}
  force_pid: {kp: 0.5, ki: 5.0}
  delta_frc: 0.01

simulation:
  scene: cut
  settings: {material_threshold_n: 5.0, inclination_deg: 0.0}

max_contact_force: 15.0           # the skill's limits.max_contact_force [N]

commands:
  - {duration: 2.5, linear: [0, 0, -0.0108], note: down to just above the surface (27 mm)}
  - {linear: [0, 0, -0.002], until: {force_above: 2.0}, max_duration: 4.0,
     note: on down until the blade touches with 2 N}
  - {duration: 1.5, linear: [0, 0, -0.007],
     note: press in with the set point 10.5 mm further down}
  - {duration: 10.0, linear: [0.005, 0, 0],
     note: draw the pressed-in blade 50 mm along the line as it sinks into the groove}
  - {linear: [0, 0, 0.004], until: {force_below: 0.3}, max_duration: 4.0,
     note: ease off until the blade no longer presses}
  - {duration: 3.0, linear: [0, 0, 0.006], note: lift out of the groove (18 mm)}

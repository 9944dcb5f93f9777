# A teleoperated demonstration of levering a snap-fit lid open (the seed's Fig. 6): the operator
# steers the impedance-controlled Panda with a haptic device used as a velocity joystick.
# Velocities are in the task frame (origin on the lid's hinge axis, x from the hinge towards the
# lid's front edge, z out of the housing) [m/s, rad/s]. The hook starts 30 mm in front of the gap
# under the lid's front edge, at its height, pointing down and in at 45°. It goes in 6 mm lower
# (its nose 6.5 mm under the lid) and rises until the lid's underside stops it: a skill taught
# from this runs in a task frame a camera perceives a few mm and degrees off, and a hook taught
# to pass 0.5 mm under the edge would run into it.
#
#   tskill record --scene lever --operator demos/lever.operator.yaml --out runs/demo-lever
#
# Once the snap fit gives (at about 3.5 N), the light lid is carried with only about 0.27 N: its
# hinge friction (0.01 Nm) and weight over the 62 mm from the hinge to the hook. That is the
# whole load of a lifted lid here; the hook keeps touching it all the way up (one contact).
operator: scripted
description: Hook the lid's front edge, pry it open along its arc about the hinge, pull out.

tool:
  name: lever_hook
  tip: [0.0, 0.0, 0.18]
  mass: 0.25

gains:
  stiffness: {translation: [1500, 1500, 1500], rotation: 50}
  damping: {ratio: 1.0}
  force_pid: {kp: 0.3, ki: 3.0}
  delta_frc: 0.008

simulation:
  scene: lever
  settings: {inclination_deg: 0.0, snap_torque_nm: 0.2}

max_contact_force: 18.0           # the skill's limits.max_contact_force [N]

commands:
  - {duration: 3.0, linear: [-0.01, 0, -0.002],
     note: "in towards the housing (30 mm) and 6 mm down, the nose well clear under the lid"}
  - {linear: [0, 0, 0.003], until: {force_above: 1.0}, max_duration: 6.0,
     note: up until the nose presses on the lid's underside with 1 N}
  # P2: lift along the arc about the hinge (radius 62 mm), in three strokes of about 15°; the
  # snap fit gives early in the first one
  - {duration: 1.2, linear: [-0.0003, 0, 0.0125], note: break the snap and lift the lid to about 15°}
  - {duration: 1.2, linear: [-0.0036, 0, 0.0119], note: on along the arc to about 30°}
  - {duration: 1.2, linear: [-0.0067, 0, 0.0105], note: on along the arc to about 44°}
  - {duration: 0.6, linear: [0, 0, 0], note: hold the lid open a moment}
  - {duration: 2.0, linear: [0.015, 0, 0.015], note: pull the hook out away and up (30 mm)}

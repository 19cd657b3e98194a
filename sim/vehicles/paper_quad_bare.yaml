# The paper's platform without the gripper arm (2.5 kg, hover at 38 %): the "no gripper" rows.
# Without the arm the battery sits centred again.
extends: paper_quad
name: paper_quad_bare
description: 2.5 kg quadrotor without the gripper arm
airframe:
  cog: [0.0, 0.0, -0.03]
gripper: null

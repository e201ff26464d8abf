# PAL Robotics' Talos, 32 torque-limited joints (legs 6+6, torso 2, arms 7+7, grippers 1+1, head 2),
# 90 kg, 1.5 m, as shipped by the example-robot-data package (robots/talos_data/robots/talos_reduced.urdf).
# Its URDF is one as robots come: Gazebo blocks with sensor plugins (<plugin filename="lib...so">),
# transmissions and commented-out XML, all ignored by the URDF reader (controller/urdf_file.py).
name: talos
urdf:
  package: example-robot-data
  path: robots/talos_data/robots/talos_reduced.urdf
root_body: base_link
armature: 0.1           # kg m^2: the SRDF's rotor inertia (1e-5) times its gear ratio (100) squared, every hinge
friction_coefficient: 0.8

# The soles: left_sole_link / right_sole_link are the URDF's sole frames, 10.7 cm under the ankles
# (z up, x forward at home). The foot collision meshes are the whole foot shell; each foot touches
# through a box of the sole rectangle instead (sole_box), 21 x 13 cm as in PAL's own controllers.
contacts:
  left_foot:  {body: left_sole_link, type: flat, center: [0.0, 0.0, 0.0], size: [0.2, 0.13], sole_box: true}
  right_foot: {body: right_sole_link, type: flat, center: [0.0, 0.0, 0.0], size: [0.2, 0.13], sole_box: true}

frames:
  pelvis:     {body: base_link}
  torso:      {body: torso_2_link}
  head:       {body: rgbd_link}
  left_hand:  {body: gripper_left_base_link}
  right_hand: {body: gripper_right_base_link}
  left_foot:  {body: left_sole_link}
  right_foot: {body: right_sole_link}

gaze_axis: [1.0, 0.0, 0.0]

# Home: PAL's "half_sitting" posture (talos_data/srdf/talos.srdf), the grippers half open (their
# zero is a stop).
home:
  leg_left_3_joint: -0.411354
  leg_left_4_joint: 0.859395
  leg_left_5_joint: -0.448041
  leg_left_6_joint: -0.001708
  leg_right_3_joint: -0.411354
  leg_right_4_joint: 0.859395
  leg_right_5_joint: -0.448041
  leg_right_6_joint: -0.001708
  torso_2_joint: 0.006761
  arm_left_1_joint: 0.25847
  arm_left_2_joint: 0.173046
  arm_left_3_joint: -0.0002
  arm_left_4_joint: -0.525366
  arm_left_7_joint: 0.1
  arm_right_1_joint: -0.25847
  arm_right_2_joint: -0.173046
  arm_right_3_joint: 0.0002
  arm_right_4_joint: -0.525366
  arm_right_7_joint: 0.1
  gripper_left_joint: -0.5
  gripper_right_joint: -0.5

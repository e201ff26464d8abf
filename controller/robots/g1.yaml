# Unitree G1, 29 DOF, as shipped by the example-robot-data package.
# Everything robot-specific lives here: adding a robot means adding one such file.
name: g1
urdf:
  package: example-robot-data          # a cmeel package installed by pip
  path: robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
root_body: pelvis
armature: 0.01        # kg m^2 reflected rotor inertia on every hinge, same in MuJoCo and Pinocchio
# Joint damping and friction: none, in MuJoCo and Pinocchio alike (the URDF declares none either).
friction_coefficient: 0.8

# Flat contact surfaces: sole rectangle in the body frame (centre, axis-aligned size x, y).
contacts:
  left_foot:
    body: left_ankle_roll_link
    type: flat
    center: [0.035, 0.0, -0.035]
    size: [0.17, 0.05]
  right_foot:
    body: right_ankle_roll_link
    type: flat
    center: [0.035, 0.0, -0.035]
    size: [0.17, 0.05]
  left_hand:
    body: left_rubber_hand
    type: point
    center: [0.055, 0.0, 0.0]
  right_hand:
    body: right_rubber_hand
    type: point
    center: [0.055, 0.0, 0.0]
  # Flat hand contacts (seed Fig. 12): the back of each hand, the outer face of its collision box
  # (below), for a hand laid flat on a surface with its CoP controlled. The palm side cannot lie
  # flat: the wrist links reach 4 cm below its plane. x runs along the fingers; z points from the
  # surface into the hand, as a sole's z points from the floor into the foot.
  left_hand_flat:
    body: left_rubber_hand
    type: flat
    center: [0.0727, 0.0107, 0.0123]
    rpy: [1.6135, 0.0343, -0.2629]
    size: [0.1426, 0.1062]
  right_hand_flat:
    body: right_rubber_hand
    type: flat
    center: [0.0728, -0.0109, 0.0123]
    rpy: [-1.6135, 0.0344, 0.2629]
    size: [0.1426, 0.1062]

# Collision boxes for links whose URDF has visual meshes only: the rubber hands. Each is the
# oriented bounding box of the link's visual mesh (centre, full size and rpy in the link frame),
# so the hands can touch a table or hold an object.
collision_boxes:
  right_rubber_hand: {center: [0.0669, 0.0109, 0.0113], size: [0.0453, 0.1062, 0.1426], rpy: [1.6052, 0.0427, 1.8352]}
  left_rubber_hand: {center: [0.0668, -0.0110, 0.0113], size: [0.0451, 0.1062, 0.1426], rpy: [1.6051, -0.0427, 1.3064]}

# Named operational frames: a body plus an offset (position, optional rpy) in that body's frame.
frames:
  pelvis:      {body: pelvis}
  torso:       {body: torso_link}
  head:        {body: torso_link, position: [0.0576, 0.0175, 0.43], rpy: [0.0, 0.8308, 0.0]}  # the d435 camera, pitched down
  left_hand:   {body: left_rubber_hand, position: [0.055, 0.0, 0.0]}
  right_hand:  {body: right_rubber_hand, position: [0.055, 0.0, 0.0]}
  # A tool's nose held in the right hand (seed Fig. 4's screwgun): the fingertip end of the hand's
  # collision box (below), z along the tool axis (the box's long side, out of the fingers).
  right_tool:  {body: right_rubber_hand, position: [0.1357, 0.0294, 0.0088], rpy: [1.6052, 0.0427, 1.8352]}
  left_foot:   {body: left_ankle_roll_link, position: [0.035, 0.0, -0.035]}
  right_foot:  {body: right_ankle_roll_link, position: [0.035, 0.0, -0.035]}

# Where goals set live (GUI, teleop, wbosc commands) may lie, world frame, m: every point goal in
# the box, the centre of mass at a height in com_height. The robot stands at the origin.
workspace:
  box: {min: [-1.2, -1.2, 0.0], max: [1.2, 1.2, 1.8]}
  com_height: [0.40, 0.80]

# Axis of the head frame that the gaze task points at its target.
gaze_axis: [1.0, 0.0, 0.0]

# Home posture (radians); joints not listed are 0. The base is placed so the soles touch the floor.
home:
  left_hip_pitch_joint: -0.25
  left_knee_joint: 0.5
  left_ankle_pitch_joint: -0.25
  right_hip_pitch_joint: -0.25
  right_knee_joint: 0.5
  right_ankle_pitch_joint: -0.25
  left_shoulder_pitch_joint: 0.2
  left_shoulder_roll_joint: 0.25
  left_elbow_joint: 0.9
  right_shoulder_pitch_joint: 0.2
  right_shoulder_roll_joint: -0.25
  right_elbow_joint: 0.9

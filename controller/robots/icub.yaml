# iCub (IIT), full body: 32 torque-limited joints (legs 6+6, torso 3, arms 7+7, neck 3), 28 kg,
# as shipped by the example-robot-data package (robots/icub_description/robots/icub.urdf).
# A second humanoid that differs from the G1 where it matters for "one YAML file per robot":
# Pinocchio and the URDF order its joints differently (the plant maps them by name), its meshes
# are COLLADA (converted once for MuJoCo, see controller/mesh_cache.py), its URDF declares joint
# damping, its ankle links have no inertia, its root frame points backwards and its feet are domed.
name: icub
urdf:
  package: example-robot-data
  path: robots/icub_description/robots/icub.urdf
root_body: base_link
armature: 0.01          # kg m^2 reflected rotor inertia on every hinge, same in MuJoCo and Pinocchio
# Joint damping and friction: none, in MuJoCo and Pinocchio alike. The URDF's <dynamics damping="1">
# is ignored on both sides (the controller's model has no joint damping).
minimum_inertia: 1.0e-6 # kg m^2: 12 links with mass (l/r_ankle_2, the right leg, head...) have a zero
                        # inertia tensor, which MuJoCo rejects; both sides get this moment instead
friction_coefficient: 0.8
home_base_rpy: [0.0, 0.0, 3.141592653589793]   # root_link's x points backwards: face +x like the G1

# The soles: l_sole / r_sole are the URDF's sole frames (z up, x forward at home). The collision
# meshes are domed (3 contact points in a 3 cm patch), so each foot touches through a box of the
# sole rectangle instead (sole_box), 15 x 6 cm, its centre 4.8 cm ahead of the sole frame.
contacts:
  left_foot:  {body: l_sole, type: flat, center: [0.048, 0.0, 0.0], size: [0.15, 0.06], sole_box: true}
  right_foot: {body: r_sole, type: flat, center: [0.048, 0.0, 0.0], size: [0.15, 0.06], sole_box: true}

# Named operational frames, world-aligned in the home posture (rpy = the link's home rotation undone),
# so skills written for the G1's frame names carry over (pelvis upright = [0, 0, 0]). `head` and
# `torso` are links of the URDF already (their own axes: the head link's x points backwards).
frames:
  pelvis:     {body: root_link, rpy: [0.0, 0.0, -3.141592653589793]}
  head:       {body: head}
  left_hand:  {body: l_hand, rpy: [1.282, 0.1162, -0.3959]}
  right_hand: {body: r_hand, rpy: [1.8596, -0.1162, -0.3959]}
  left_foot:  {body: l_sole, position: [0.048, 0.0, 0.0]}
  right_foot: {body: r_sole, position: [0.048, 0.0, 0.0]}

gaze_axis: [-1.0, 0.0, 0.0]   # the head link's -x looks forward

# Home posture (radians): knees bent, soles level, arms forward and out; other joints 0.
home:
  l_hip_pitch: 0.3
  l_knee: -0.6
  l_ankle_pitch: -0.3
  r_hip_pitch: 0.3
  r_knee: -0.6
  r_ankle_pitch: -0.3
  l_shoulder_pitch: -0.3
  l_shoulder_roll: 0.4
  l_elbow: 0.8
  r_shoulder_pitch: -0.3
  r_shoulder_roll: 0.4
  r_elbow: 0.8

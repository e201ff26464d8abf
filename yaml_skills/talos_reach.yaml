# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# reach.yaml on Talos (controller/robots/talos.yaml): the same state machine, the table, box and
# hand targets scaled to a 1.5 m robot. What reach.yaml shows: a scene, scene-object goals ({object: ..., offset: ...}, read when a state is entered),
# feasibility-driven transitions (`infeasible`, Eq 45), timeouts with a fallback state, an
# operator confirmation, and tasks added on top of an inherited stack (lower priority: last).
name: talos_reach
description: Talos - gaze at the box, reach it with the right hand, hold, return home.
robot: talos

scene:
  - {name: table, shape: box, size: [0.5, 0.8, 0.85], position: [0.6, 0.0, 0.425], rgba: [0.55, 0.4, 0.3, 1.0]}
  - name: box
    shape: box
    size: [0.06, 0.06, 0.06]
    position: [0.45, -0.3, 0.88]                 # resting on the table top (z = 0.85)
    mobility: mocap                              # kinematic: the operator can move it...
    teleop: true                                 # ...from the GUI / teleop
    rgba: [0.9, 0.2, 0.2, 1.0]

parameters:
  above_box: [-0.03, 0.0, 0.2]                   # gripper base relative to the box centre (world axes): fingertips above it
  hand_home: [0.109, -0.434, 0.782]              # right hand position in the home posture (world)
  hand_raised: [0.25, -0.36, 1.1]                # in front of the chest, above the table top

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:                                       # the neck's stops first: the box sits below the gaze's pitch range
      - {name: neck_limits, type: joint_limits, joints: ["head_*"], margin: 0.05}
      - {name: com, type: com, kp: 400.0}                                     # balance, hold
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}

  look:
    base: stand
    tasks:                                       # new tasks are appended: below com and pelvis
      - {name: gaze, type: gaze, goal: {object: box}, kp: 100.0, max_velocity: 1.0}
    transitions:
      - {to: lift, when: {converged: {task: gaze, error: 0.05}}}
    timeout: 5.0
    on_timeout: lift                             # move on anyway if the gaze is slow

  lift:                                          # raise the hand first: a straight line from the
    base: look                                   # hip to the box would go through the table edge
    tasks:
      - name: right_hand
        type: position
        frame: right_hand
        kp: 400.0
        goal: {ramp: {to: $hand_raised, duration: 1.5}}
        before: gaze                             # new tasks go last unless placed: above the gaze
    transitions:
      - {to: reach, when: {converged: {task: right_hand, error: 0.02}}}
    timeout: 4.0
    on_timeout: retract

  reach:
    base: lift
    tasks:
      - {name: right_hand, goal: {ramp: {to: {object: box, offset: $above_box}, duration: 2.0}}}
    transitions:
      - to: hold
        when: {converged: {task: right_hand, error: 0.01, speed: 0.02}}
      - to: retract                              # the arm is stretched out: give up
        when: {infeasible: {task: right_hand, condition: 1000.0, for: 0.5}}
    timeout: 8.0
    on_timeout: retract

  hold:
    base: reach
    tasks:
      - {name: right_hand, goal: {frame: right_hand}}   # hold where the hand is at state entry
    transitions:
      - {to: retract, when: {any: [{after: 2.0}, {event: release}]}, confirm: true}
    timeout: null
    on_timeout: null

  retract:
    base: reach
    tasks:
      - {name: right_hand, goal: {ramp: {to: $hand_home, duration: 2.0}}}
    remove_tasks: [gaze]
    transitions:
      - {to: home, when: {converged: {task: right_hand, error: 0.01}}}
    timeout: 6.0
    on_timeout: home

  home:
    base: stand                                  # the posture task brings the arm home

initial_state: look
terminal: [home]

# What a run must achieve (checked by `wbosc run --headless` and `pytest yaml_skills/`): bounds a
# modest margin above what the skill achieves on this robot (measured 2026-12-23: hand error max
# 4.6 cm at the start of the retract, CoM 1.1 mm; 127 ticks with some torque at its effort limit,
# a count bounded here so that more is caught).
expect:
  final_state: home
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    lift: {by: 1.6}
    reach: {by: 3.1}
    hold: {by: 5.1}
    retract: {by: 7.1}
    home: {by: 9.1}
  tasks:                                      # m or rad
    com: {err_max: 0.0013, err_rms: 0.0002}
    pelvis: {err_max: 0.0025, err_rms: 0.0004}
    gaze: {err_max: 1.2, err_rms: 0.33}
    right_hand: {err_max: 0.052, err_rms: 0.0083}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 150
  joint_limit_hits: 0

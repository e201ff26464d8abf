# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# reach.yaml on the iCub (controller/robots/icub.yaml): the same state machine, the table, box and
# hand targets scaled to a 1 m robot. What reach.yaml shows: a scene, scene-object goals ({object: ..., offset: ...}, read when a state is entered),
# feasibility-driven transitions (`infeasible`, Eq 45), timeouts with a fallback state, an
# operator confirmation, and tasks added on top of an inherited stack (lower priority: last).
name: icub_reach
description: iCub - gaze at the box, reach it with the right hand, hold, return home.
robot: icub

scene:
  - {name: table, shape: box, size: [0.3, 0.6, 0.45], position: [0.45, 0.0, 0.225], rgba: [0.55, 0.4, 0.3, 1.0]}
  - name: box
    shape: box
    size: [0.05, 0.05, 0.05]
    position: [0.33, -0.14, 0.475]                # resting on the table top (z = 0.45)
    mobility: mocap                              # kinematic: the operator can move it...
    teleop: true                                 # ...from the GUI / teleop
    rgba: [0.9, 0.2, 0.2, 1.0]

parameters:
  above_box: [-0.04, 0.0, 0.08]                  # hand target relative to the box centre (world axes): hovering above it
  hand_home: [0.2, -0.189, 0.565]                # right hand position in the home posture (world)
  hand_raised: [0.2, -0.17, 0.62]                # in front of the chest, above the table top

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:                                       # the neck's stops first: the box sits below the gaze's pitch range
      - {name: neck_limits, type: joint_limits, joints: ["neck_*"], margin: 0.05}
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

# What a run must achieve (checked by `wbosc run --headless`, collected by `pytest yaml_skills/`):
# bounds are this skill's own measured values (2026-12-23) plus a margin: +50 % on errors and
# tick counts (a count of 0 stays 0), +10 % on the times states are entered.
expect:
  final_state: home
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    lift: {by: 1.1}
    reach: {by: 2.7}
    hold: {by: 4.9}
    retract: {by: 7.1}
    home: {by: 9.3}
  tasks:                                      # m or rad
    neck_limits: {err_max: 0.024, err_rms: 0.0036}
    com: {err_max: 0.00046, err_rms: 0.00011}
    pelvis: {err_max: 0.0024, err_rms: 0.00052}
    gaze: {err_max: 1.3, err_rms: 0.29}
    right_hand: {err_max: 0.0073, err_rms: 0.0019}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

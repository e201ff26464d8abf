# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Carry a box between the palms and steer it from the keyboard (seed Sec. 4.3, Fig. 14: "object
# trajectories were provided by a user using keyboard commands"). The dual-arm augmented object:
# position of the hands' midpoint (Eq 60-61) and 2D orientation of the line between them
# (Eq 62-66), both PD, follow a teleoperable marker; the squeeze is force controlled with a
# purely integral law on the force the palms feel (Eq 67-69). Live: pick `target` in the GUI's
# teleoperation panel (or run `wbosc teleop`) and move it with I/K J/L U/O (x, y, z) and N/M (yaw).
# `wbosc experiments --only fig14` does that through `wbosc teleop --send` and measures the box
# and the squeeze in MuJoCo.
name: box_teleop
description: Grasp a box between the palms, lift it, then follow a marker moved from the keyboard.
robot: g1
physics: {impratio: 10, noslip_iterations: 5}   # a sustained grasp: stop friction from creeping

scene:
  - {name: post, shape: box, size: [0.05, 0.05, 0.81], position: [0.25, 0.0, 0.405]}
  - {name: box, shape: box, size: [0.06, 0.20, 0.08], position: [0.25, 0.0, 0.85],
     mobility: free, mass: 0.3, rgba: [0.9, 0.6, 0.2, 1.0]}
  - {name: target, shape: box, size: [0.012, 0.26, 0.012], position: [0.25, 0.0, 0.90], mobility: mocap,
     teleop: true, collide: false, rgba: [0.1, 0.8, 0.3, 0.6]}   # where the box should be: its y axis is the hand line

parameters:
  right_palm: [0.25, -0.128, 0.85]             # 5 mm off the box's sides (half width + palm)
  left_palm: [0.25, 0.128, 0.85]
  right_forward: [-0.0972, -0.0588, -0.2258]   # hands turned from hanging to pointing forward
  left_forward: [0.0972, -0.0588, 0.2258]
  squeeze: 10.0                                # N

templates:
  right_ori: {type: orientation, frame: right_hand, kp: 1000.0}   # stiff: the palms carry moments
  left_ori: {type: orientation, frame: left_hand, kp: 1000.0}

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}

  approach:
    base: stand
    tasks:
      - level:
          - {name: right, type: position, frame: right_hand, kp: 100.0,
             goal: {ramp: {to: $right_palm, duration: 1.5}}}
          - {name: left, type: position, frame: left_hand, kp: 100.0,
             goal: {ramp: {to: $left_palm, duration: 1.5}}}
      - level:
          - {use: right_ori, name: right_ori, goal: {ramp: {to: $right_forward, duration: 1.5}}}
          - {use: left_ori, name: left_ori, goal: {ramp: {to: $left_forward, duration: 1.5}}}
    transitions:
      - {to: grasp, when: {after: 1.8}}

  grasp:
    base: stand
    tasks:
      - {name: object, type: object_position, kp: 1000.0}
      - {name: object_ori, type: object_orientation, kp: 400.0}
      - {name: squeeze, type: dual_hand_tension, goal: $squeeze, ki: 20.0}
      - level:
          - {use: right_ori, name: right_ori}
          - {use: left_ori, name: left_ori}
    transitions:
      - {to: lift, when: {all: [{after: 0.5}, {converged: {task: squeeze, error: 0.5}}]}}
    timeout: 3.0

  lift:
    base: grasp
    tasks:
      - {name: object, goal: {ramp: {to: {object: target}, duration: 1.0}}}
    transitions:
      - {to: teleop, when: {all: [{after: 1.2}, {converged: {task: object, error: 0.005}}]}}
    timeout: 4.0

  teleop:                                      # the object follows the marker the operator moves
    base: grasp
    tasks:
      - {name: object, goal: {object: target, follow: true}}
      - {name: object_ori, goal: {object: target, follow: true}}
    transitions: []                            # (not grasp's)
    timeout: null

initial_state: approach
terminal: [teleop]

# What a run must achieve (checked by `wbosc run --headless`, collected by `pytest yaml_skills/`):
# bounds are this skill's own measured values (2026-12-23) plus a margin: +50 % on errors and
# tick counts (a count of 0 stays 0), +10 % on the times states are entered.
expect:
  final_state: teleop
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    grasp: {by: 2}
    lift: {by: 2.6}
    teleop: {by: 3.9}
  tasks:                                      # m or rad
    com: {err_max: 0.00034, err_rms: 0.0002}
    pelvis: {err_max: 0.0029, err_rms: 0.0018}
    right: {err_max: 0.018, err_rms: 0.0096}
    left: {err_max: 0.018, err_rms: 0.0095}
    right_ori: {err_max: 0.19, err_rms: 0.14}
    left_ori: {err_max: 0.19, err_rms: 0.14}
    object: {err_max: 0.0063, err_rms: 0.0047}
    object_ori: {err_max: 0.0033, err_rms: 0.0016}   # 2026-12-24, orientation ramps along SO(3) fed forward:
                                                       # 0.0022 / 0.0011 (0.0027-0.0030 max before, from a perturbed home)
    squeeze: {err_max: 15, err_rms: 1.7}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

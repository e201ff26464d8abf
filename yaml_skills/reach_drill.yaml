# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Reach for a drill on a high shelf while the elbow would cross its limit (seed Fig. 8,
# Proposition 1). The grip (a hand pose close in front of the right shoulder) needs the elbow
# folded past its physical stop if the torso stays upright. The joint-limit task, at the highest
# priority, locks the elbow a margin before the stop; the reach runs in its null space: the
# upright-torso task, below the reach, gives way and the torso leans so that the hand gets there
# with the elbow locked. Lifting the drill is a new hand command: it unlocks the elbow (Fig. 8c),
# which now moves away from the stop. `wbosc experiments --only fig8` measures it in MuJoCo
# (elbow margin, final hand error, lock and unlock times) next to a run without the lock.
name: reach_drill
description: Reach a drill close in front of the shoulder; the elbow locks before its stop; lifting it unlocks the elbow.
robot: g1

scene:
  - {name: shelf, shape: box, size: [0.24, 0.40, 0.93], position: [0.40, -0.18, 0.465], rgba: [0.55, 0.4, 0.3, 1.0]}
  - {name: drill, shape: cylinder, size: [0.022, 0.14], position: [0.19, -0.15, 1.00], mobility: mocap,
     collide: false, rgba: [0.95, 0.75, 0.1, 1.0]}

parameters:
  grip: [0.152, -0.165, 1.033]        # right hand at the drill's handle (world)
  grip_rpy: [-0.244, -0.498, 0.073]   # palm turned to the handle
  lifted: [0.28, -0.165, 1.00]        # the drill lifted off the shelf and brought forward

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: limits, type: joint_limits, margin: 0.1,
         joints: ["right_shoulder_*", "right_elbow_joint", "right_wrist_*"]}
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
      - {name: right_hand, type: pose, frame: right_hand, kp: 200.0}
      - {name: torso, type: orientation, frame: torso, goal: [0, 0, 0], kp: 100.0}   # upright, below the reach
    posture: {goal: home, kp: 50.0}

  reach:
    base: stand
    tasks:
      - {name: right_hand, goal: {ramp: {to: {position: $grip, rpy: $grip_rpy}, duration: 2.0}}}
    transitions:                          # at the grip, held for a moment (the elbow stays locked)
      - {to: lift, when: {all: [{after: 2.7}, {converged: {task: right_hand, error: 0.01, speed: 0.02}}]}}
    timeout: 5.0

  lift:                                   # a new hand command: the elbow is unlocked (Fig. 8c)
    base: stand
    tasks:                                # a fixed goal (speed-limited): the hand heads away at once
      - {name: right_hand, goal: {position: $lifted, rpy: $grip_rpy}, max_velocity: 0.4}
    transitions:
      - {to: done, when: {converged: {task: right_hand, error: 0.01, speed: 0.02}}}
    timeout: 4.0

  done:
    base: lift

initial_state: reach
terminal: [done]

# What a run must achieve (checked by `wbosc run --headless`, collected by `pytest yaml_skills/`):
# bounds are this skill's own measured values (2026-12-23) plus a margin: +50 % on errors and
# tick counts (a count of 0 stays 0), +10 % on the times states are entered.
expect:
  final_state: done
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    lift: {by: 3}
    done: {by: 3.6}
  tasks:                                      # m or rad
    limits: {err_max: 0.02, err_rms: 0.0031}
    com: {err_max: 0.00024, err_rms: 7.7e-5}
    pelvis: {err_max: 0.0072, err_rms: 0.0012}
    right_hand: {err_max: 0.33, err_rms: 0.16}
    torso: {err_max: 0.017, err_rms: 0.0047}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 30
  joint_limit_hits: 0

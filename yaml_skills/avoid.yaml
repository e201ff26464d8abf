# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Reach for a point behind a ball (seed Fig. 9 and 13, Proposition 1). Constraints are tasks of
# the highest priority: joint limits lock the right arm's joints before their stops (locking
# attractor) and an obstacle task keeps the right hand a safety distance from the ball (repulsion
# field). The reach runs in what they leave: it stops at the ball, its prioritized Jacobian loses
# rank (κ, Eq 45, goes to infinity) and the `infeasible` transition gives the reach up, as the
# seed's planner removes the hand task. Live, move the ball with the teleop keys and the hand
# gives way.
name: avoid
description: Reach behind a ball; the obstacle task wins, the reach is found infeasible and retracted.
robot: g1

scene:
  - {name: ball, shape: sphere, size: [0.05], position: [0.32, -0.22, 0.80], mobility: mocap,
     teleop: true, rgba: [0.2, 0.5, 0.9, 1.0]}

parameters:
  behind_ball: [0.46, -0.22, 0.80]             # the reach target, on the far side of the ball
  hand_home: [0.095, -0.26, 0.64]              # right hand in the home posture (world)

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:                                       # constraints first (Proposition 1)
      - {name: limits, type: joint_limits, joints: ["right_*_joint"], margin: 0.1}
      - {name: keep_off_ball, type: obstacle, object: ball, safety_distance: 0.04,
         influence_distance: 0.12, spheres: [{frame: right_hand, radius: 0.06}], kp: 400.0}
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}

  reach:
    base: stand
    tasks:
      - {name: right_hand, type: position, frame: right_hand, kp: 200.0,
         goal: {ramp: {to: $behind_ball, duration: 2.5}}}
    transitions:
      - to: retract                              # the ball is in the way: give the reach up
        when: {infeasible: {task: right_hand, condition: 1000.0, for: 0.3}}
      - {to: retract, when: {converged: {task: right_hand, error: 0.01}}}   # ball moved away
    timeout: 6.0
    on_timeout: retract

  retract:
    base: reach
    tasks:
      - {name: right_hand, goal: {ramp: {to: $hand_home, duration: 2.0}}}
    transitions:
      - {to: home, when: {converged: {task: right_hand, error: 0.01}}}
    timeout: 5.0
    on_timeout: home

  home:
    base: stand

initial_state: reach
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
    retract: {by: 1.1}
    home: {by: 3.3}
  tasks:                                      # m or rad
    com: {err_max: 4.9e-5, err_rms: 5.4e-6}
    pelvis: {err_max: 2.6e-5, err_rms: 4.1e-6}
    right_hand: {err_max: 0.19, err_rms: 0.095}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

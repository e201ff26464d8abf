# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Two balls sweep past the robot at more than 1 m/s (seed Fig. 13, Sec. 4.2). Obstacle avoidance
# is the highest priority (repulsion fields on spheres that enclose the right hand's and the
# head's meshes); CoM, pelvis, the hand and the posture come after it in that order.
# (a) The first ball passes just in front of the right hand, which is told to stay where it is:
#     the two objectives conflict, the hand task's prioritized Jacobian loses rank (κ → ∞, Eq 45)
#     and the `infeasible` transition removes the hand task, as the seed's planner does.
# (b) The second ball passes just in front of the head: the whole body gives way (the posture,
#     lowest, changes) while balance is kept. `wbosc experiments --only fig13` measures the
#     distances in MuJoCo on every tick.
name: fast_obstacles
description: A ball sweeps past the held hand (the hand task is removed), then one past the head (the body avoids it).
robot: g1

scene:
  - {name: hand_ball, shape: sphere, size: [0.05], position: [0.35, 0.9, 0.86], mobility: mocap,
     rgba: [0.9, 0.3, 0.2, 1.0], motion: {ramp: {to: [0.35, -1.3, 0.86], duration: 3.6}}}   # 1.15 m/s at the hand
  - {name: head_ball, shape: sphere, size: [0.06], position: [0.19, 2.2, 1.2], mobility: mocap,
     rgba: [0.2, 0.4, 0.9, 1.0], motion: {ramp: {to: [0.19, -2.2, 1.2], duration: 7.0}}}      # 1.18 m/s at the head

parameters:
  hand_front: [0.22, -0.2, 0.85]               # right hand held in front of the chest, in the first ball's path

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - level:                                   # obstacle avoidance first; the spheres enclose the hand's and head's meshes
          - {name: keep_off_hand, type: obstacle, object: hand_ball, safety_distance: 0.03, influence_distance: 0.15,
             spheres: [{frame: right_hand, radius: 0.10}], kp: 400.0}
          - {name: keep_off_head, type: obstacle, object: head_ball, safety_distance: 0.03, influence_distance: 0.15,
             spheres: [{frame: torso, offset: [0.008, 0.0, 0.384], radius: 0.13}], kp: 400.0}
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}

  raise:
    base: stand
    tasks:
      - {name: right_hand, type: position, frame: right_hand, kp: 200.0, goal: {ramp: {to: $hand_front, duration: 1.0}}}
    transitions:
      - {to: hold, when: {converged: {task: right_hand, error: 0.01}}}
    timeout: 3.0

  hold:                                          # (a): the hand stays put until the ball makes it infeasible
    base: raise
    tasks:
      - {name: right_hand, goal: $hand_front}
    transitions:
      - {to: released, when: {infeasible: {task: right_hand, condition: 1000.0, for: 0.02}}}
    timeout: 3.0
    on_timeout: released

  released:                                      # (b): no hand task; the body gives way to the second ball
    base: stand
    transitions:
      - {to: done, when: {after: 3.0}}

  done:
    base: stand

initial_state: raise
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
    hold: {by: 1.1}
    released: {by: 1.8}
    done: {by: 5.1}
  tasks:                                      # m or rad
    com: {err_max: 4.9e-5, err_rms: 5.8e-6}
    pelvis: {err_max: 0.00038, err_rms: 5.1e-5}
    right_hand: {err_max: 0.00046, err_rms: 8.7e-5}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

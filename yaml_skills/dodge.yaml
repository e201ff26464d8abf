# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# A ball swings at the right hand, which is told to stay where it is (seed Fig. 13a). The obstacle
# task has the higher priority, so the hand gives way while the ball is close and returns when it
# has gone; meanwhile the hand task is infeasible (κ = ∞, shown in red in the GUI) and balance is
# never at stake. Shows: a scripted moving obstacle (`motion:` of a mocap object, on the run's
# clock), one-sided repulsion, constraints above goals (Proposition 1).
name: dodge
description: The right hand holds still in front of the chest; a swinging ball pushes it aside twice.
robot: g1

scene:
  - name: ball
    shape: sphere
    size: [0.05]
    position: [0.52, -0.2, 0.85]
    mobility: mocap
    rgba: [0.9, 0.3, 0.2, 1.0]
    motion: {sinusoid: {amplitude: [0.17, 0.0, 0.0], frequency: 0.25, phase: 1.5708}}  # x 0.69 -> 0.35 -> 0.69 every 4 s

parameters:
  hand_front: [0.22, -0.2, 0.85]               # in front of the chest, in the ball's path

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: keep_off_ball, type: obstacle, object: ball, safety_distance: 0.03, influence_distance: 0.10,
         spheres: [{frame: right_hand, radius: 0.07}], kp: 400.0}
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
      - {name: right_hand, type: position, frame: right_hand, kp: 200.0}
    posture: {goal: home, kp: 50.0}

  raise:
    base: stand
    tasks:
      - {name: right_hand, goal: {ramp: {to: $hand_front, duration: 1.5}}}
    transitions:
      - {to: hold, when: {converged: {task: right_hand, error: 0.01}}}
    timeout: 4.0

  hold:                                          # the goal stays put: the ball pushes the hand aside
    base: raise
    tasks:
      - {name: right_hand, goal: $hand_front}
    transitions:
      - {to: done, when: {after: 8.0}}           # two passes of the ball
    timeout: null                                # (raise's 4 s timeout does not apply here)

  done:
    base: hold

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
    hold: {by: 2.8}
    done: {by: 11.6}
  tasks:                                      # m or rad
    com: {err_max: 4.9e-5, err_rms: 3.0e-6}
    pelvis: {err_max: 2.6e-5, err_rms: 2.4e-6}
    right_hand: {err_max: 0.092, err_rms: 0.037}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

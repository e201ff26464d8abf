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

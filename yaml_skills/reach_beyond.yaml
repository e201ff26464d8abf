# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Seed Fig. 10, task feasibility during a reach (Sec. 3.4, Eq 45): the right hand reaches for a
# ball low and far out to the right, farther than the robot can stretch with its joints within
# their limits and its balance kept. Joint limits (waist, hips, right arm) are the highest
# priority: each joint is locked a margin before its stop (Prop. 1); balance (CoM over the feet)
# comes next; the reach works in what is left. As the joints lock one after another the
# redundancy runs out and the reach's prioritized Jacobian becomes singular: κ rises past the
# skill's threshold, the `infeasible` transition reports it and the reach is given up (the hand
# holds where it got to). The singular directions of the reach, its uncontrollable space, are in
# the telemetry (red arrows at the hand in the GUI). `wbosc experiments --only fig10` measures it.
name: reach_beyond
description: Reach for a ball beyond the robot's reach; joints lock at their limits, the reach becomes infeasible and is given up.
robot: g1

scene:
  - {name: ball, shape: sphere, size: [0.05], position: [0.30, -0.85, 0.45], mobility: mocap, collide: false,
     rgba: [0.9, 0.3, 0.2, 1.0]}

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: limits, type: joint_limits, margin: 0.05,
         joints: ["waist_*", "*_hip_*", "right_shoulder_*", "right_elbow_joint", "right_wrist_*"]}
      - {name: com, type: com, kp: 400.0}
    posture: {goal: home, kp: 50.0}

  reach:
    base: stand
    tasks:
      - {name: right_hand, type: position, frame: right_hand, kp: 100.0, max_velocity: 0.1,
         goal: {ramp: {to: {object: ball}, duration: 6.0}}}
    transitions:
      - {to: blocked, when: {infeasible: {task: right_hand, condition: 20.0, for: 0.02}}}
      - {to: done, when: {converged: {task: right_hand, error: 0.01}}}
    timeout: 6.0

  blocked:                                       # reported infeasible: the reach is given up
    base: stand
    posture: {kp: 5.0}                           # the arm sinks back to the posture slowly (no jerk back to home)
    transitions:
      - {to: done, when: {after: 1.0}}

  done:
    base: blocked

initial_state: reach
terminal: [done]

expect:                                        # measured: blocked at 2.85 s, done at 3.85 s
  final_state: done
  completed: true
  fell: false
  safe_mode: false
  states:                                      # entered by (s)
    blocked: {by: 3.5}
    done: {by: 4.5}
  tasks:                                       # m or rad
    limits: {err_max: 0.06, err_rms: 0.012}
    com: {err_max: 0.0006, err_rms: 0.0001}
    right_hand: {err_max: 0.001, err_rms: 0.0002}
  contacts:                                    # the right sole lifts for 2 ticks as the reach is given up
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 5, slipping_ticks: 15}
  saturated_ticks: 130                         # measured 86, around the moment the reach is given up
  joint_limit_hits: 0

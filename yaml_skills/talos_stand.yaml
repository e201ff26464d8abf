# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# stand.yaml on Talos (controller/robots/talos.yaml): the same state machine, with the CoM
# targets scaled to a 1.5 m, 90 kg robot whose soles are 13 cm wide. What stand.yaml shows:
#   * `stance` is an abstract base state; the others inherit it with `base:` and only say
#     what changes (tasks are merged by name, so `com` keeps its gains and priority);
#   * tasks are listed highest priority first; `posture` takes what is left;
#   * goals are constants, $parameters, frame references or ramps (from = value at state entry).
name: talos_stand
description: Talos - CoM over the left foot and back, lower and rise, on two flat feet.
robot: talos

parameters:
  balance_kp: 400.0
  over_left: [0.0, -0.03, 0.877]    # CoM target relative to the left sole: 3 cm inside it, standing height
  centre: [-0.009, 0.0, 0.877]      # CoM between the feet (world), standing height
  low: [-0.009, 0.0, 0.817]         # 6 cm lower

templates:
  balance: {type: com, kp: $balance_kp}          # kd defaults to 2*sqrt(kp)

states:
  stance:
    abstract: true                               # a base only: never entered
    contacts: [left_foot, right_foot]
    tasks:
      - {use: balance, name: com}                # priority 0: balance (goal omitted: hold)
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0.0, 0.0, 0.0], kp: 400.0}
    posture: {goal: home, kp: 50.0}              # residual posture in the remaining null space
    internal_forces:
      tensions: {left_foot-right_foot: 0.0}      # no squeeze between the feet; CoPs at sole centres
    timeout: 10.0                                # no transition within 10 s: the skill fails

  settle:
    base: stance
    transitions:
      - {to: shift_left, when: {after: 0.5}}

  shift_left:
    base: stance
    tasks:
      - name: com
        goal: {ramp: {to: {frame: left_foot, offset: $over_left}, duration: 2.0}}
    transitions:
      - to: back_to_centre
        when: {converged: {task: com, error: 0.005, speed: 0.01}}
        confirm: true                            # step-by-step mode: wait for the operator

  back_to_centre:
    base: stance
    tasks:
      - {name: com, goal: {ramp: {to: $centre, duration: 2.0}}}
    transitions:
      - {to: lower, when: {converged: {task: com, error: 0.005}}}

  lower:
    base: back_to_centre
    tasks:
      - {name: com, goal: {ramp: {to: $low, duration: 1.5}}}
    transitions:                                 # a plain value: replaces the inherited list
      - {to: rise, when: {converged: {task: com, error: 0.005}}}

  rise:
    base: back_to_centre                         # ramps back to $centre, then `done`
    transitions:
      - {to: done, when: {converged: {task: com, error: 0.005, speed: 0.01}}}

  done:
    base: stance                                 # holds the CoM where it is
    timeout: null                                # null removes an inherited value: no timeout

initial_state: settle
terminal: [done]

# What a run must achieve (checked by `wbosc run --headless` and `pytest yaml_skills/`): bounds a
# modest margin above what the skill achieves on this robot (measured 2026-12-23: CoM error max
# 2.7e-5 m, pelvis 1.4e-5 rad, states entered at 0.5, 2.5, 4.5, 6.0, 8.0 s).
expect:
  final_state: done
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    shift_left: {by: 0.6}
    back_to_centre: {by: 2.8}
    lower: {by: 5.0}
    rise: {by: 6.7}
    done: {by: 8.9}
  tasks:                                      # m or rad
    com: {err_max: 3.2e-5, err_rms: 4.6e-6}
    pelvis: {err_max: 1.7e-5, err_rms: 1.8e-6}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Sway the centre of mass side to side while the torso turns gently, then stop smoothly.
# Shows: sinusoid goals (`center` defaults to the value at state entry; `fade_in` starts the
# oscillation from rest), two oscillating tasks, and ramps that take over from the sinusoids in
# mid-swing: a ramp without `from` leaves with the position, velocity and acceleration the
# previous goal had, so stopping at full speed is smooth (no sudden stop for the feet to absorb).
name: sway
description: CoM sways ±3 cm sideways at 0.4 Hz with a torso twist, then comes to rest.
robot: g1

parameters:
  sway_amplitude: [0.0, 0.03, 0.0]             # m, world: sideways only
  twist_amplitude: [0.0, 0.0, 0.15]            # rad: yaw of the torso
  centre: [0.03, 0.0, 0.68]                    # CoM between the feet, standing height

states:
  stance:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
      - {name: torso, type: orientation, frame: torso, kp: 100.0}         # waist joints
    posture: {goal: home, kp: 50.0}
    timeout: 10.0

  sway:
    base: stance
    tasks:
      - name: com
        goal: {sinusoid: {amplitude: $sway_amplitude, frequency: 0.4, fade_in: 1.5}}
      - name: torso                             # in phase with the CoM
        goal: {sinusoid: {center: [0, 0, 0], amplitude: $twist_amplitude, frequency: 0.4, fade_in: 1.5}}
    transitions:                                # stop after 2 periods: mid-swing, at full speed
      - {to: stop, when: {after: 5.0}}

  stop:                                          # ramps take over where the sinusoids left the goals
    base: stance
    tasks:
      - {name: com, goal: {ramp: {to: $centre, duration: 1.5}}}
      - {name: torso, goal: {ramp: {to: [0, 0, 0], duration: 1.5}}}
    transitions:
      - {to: still, when: {all: [{converged: {task: com, error: 0.003, speed: 0.01}},
                                 {converged: {task: torso, error: 0.01}}]}}

  still:
    base: stance
    timeout: null

initial_state: sway
terminal: [still]

# What a run must achieve (checked by `wbosc run --headless`, collected by `pytest yaml_skills/`):
# bounds are this skill's own measured values (2026-12-23) plus a margin: +50 % on errors and
# tick counts (a count of 0 stays 0), +10 % on the times states are entered.
expect:
  final_state: still
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    stop: {by: 5.5}
    still: {by: 7.2}
  tasks:                                      # m or rad
    com: {err_max: 5.0e-5, err_rms: 1.0e-5}
    pelvis: {err_max: 3.2e-5, err_rms: 1.3e-5}
    torso: {err_max: 0.11, err_rms: 0.063}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Look at three markers in turn (low: the G1 head camera is pitched down ~48°), then follow a ball the operator can move, then look ahead.
# Shows: gaze goals on scene objects (read once at state entry; `follow: true` reads the ball every
# tick, so the gaze follows it as the operator moves it), ramps between two object references (`from:` and `to:`), `converged`
# with a `speed` bound, templates, and `event` to move on early.
name: look_around
description: Gaze at the left, right and high markers, follow the ball, look ahead.
robot: g1

scene:
  - {name: left_marker,  shape: sphere, size: [0.04], position: [1.0, 0.5, 0.4],  rgba: [0.2, 0.6, 1.0, 1.0]}
  - {name: right_marker, shape: sphere, size: [0.04], position: [1.0, -0.5, 0.4], rgba: [1.0, 0.6, 0.2, 1.0]}
  - {name: high_marker,  shape: sphere, size: [0.04], position: [1.0, 0.0, 0.8],  rgba: [0.3, 0.9, 0.3, 1.0]}
  - {name: ball, shape: sphere, size: [0.05], position: [0.8, 0.3, 0.3],
     mobility: mocap, teleop: true, rgba: [0.9, 0.2, 0.2, 1.0]}

parameters:
  ahead: [1.1, 0.0, 0.0]                        # the floor ahead: the head camera looks ~48° down

templates:
  look: {type: gaze, kp: 80.0, max_velocity: 1.5}   # gaze: the head's optical axis

states:
  stance:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
      - {use: look, name: gaze}
    posture: {goal: home, kp: 50.0}
    timeout: 4.0

  left:
    base: stance
    tasks:
      - {name: gaze, goal: {object: left_marker}}
    transitions:
      - {to: right, when: {any: [{converged: {task: gaze, error: 0.03, speed: 0.05}}, {event: next}]}}

  right:                                        # a smooth sweep from marker to marker
    base: stance
    tasks:
      - {name: gaze, goal: {ramp: {from: {object: left_marker}, to: {object: right_marker}, duration: 1.0}}}
    transitions:
      - {to: up, when: {any: [{converged: {task: gaze, error: 0.03, speed: 0.05}}, {event: next}]}}

  up:
    base: stance
    tasks:
      - {name: gaze, goal: {ramp: {to: {object: high_marker}, duration: 0.8}}}
    transitions:
      - {to: follow_ball, when: {any: [{converged: {task: gaze, error: 0.03, speed: 0.05}}, {event: next}]}}

  follow_ball:                                  # move the ball from the GUI: the head follows it
    base: stance
    tasks:
      - {name: gaze, goal: {object: ball, follow: true}}
    transitions:
      - {to: ahead, when: {any: [{all: [{after: 1.5}, {converged: {task: gaze, error: 0.03}}]}, {event: next}]}}
    timeout: 6.0

  ahead:
    base: stance
    tasks:
      - {name: gaze, goal: {ramp: {to: $ahead, duration: 0.8}}}
    transitions:
      - {to: rest, when: {converged: {task: gaze, error: 0.02, speed: 0.05}}}

  rest:
    base: stance
    timeout: null

initial_state: left
terminal: [rest]

# What a run must achieve (checked by `wbosc run --headless`, collected by `pytest yaml_skills/`):
# bounds are this skill's own measured values (2026-12-23) plus a margin: +50 % on errors and
# tick counts (a count of 0 stays 0), +10 % on the times states are entered.
expect:
  final_state: rest
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    right: {by: 0.8}
    up: {by: 2.4}
    follow_ball: {by: 3.8}
    ahead: {by: 5.4}
    rest: {by: 6.6}
  tasks:                                      # m or rad
    com: {err_max: 4.4e-5, err_rms: 4.4e-6}
    pelvis: {err_max: 9.4e-5, err_rms: 1.3e-5}
    gaze: {err_max: 0.72, err_rms: 0.21}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 0
  joint_limit_hits: 0

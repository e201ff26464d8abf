# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Look at three markers in turn (low: the G1 head camera is pitched down ~48°), then follow a ball the operator can move, then look ahead.
# Shows: gaze goals on scene objects (an object goal is read every tick, so the gaze follows a
# teleoperated ball), ramps between two object references (`from:` and `to:`), `converged`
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
      - {name: gaze, goal: {object: ball}}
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

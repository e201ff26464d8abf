# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Seed Fig. 4, whole-body manipulation: the robot places screws on a stair with a screwgun. Many
# task objectives at once, each a coordinate vector with its Jacobian (Eq 13): balance (CoM), the
# press (the force the tool applies along its axis, force controlled, Eq 42), the tool's pose
# (its nose, frame `right_tool`, on the screw with its axis normal to the step), the gaze on the
# screw, the posture; joint limits above all (the waist and the arm locked before their stops).
# For each screw: approach above it, descend onto it, press it with 10 N for 1.5 s, lift off,
# next screw. While pressing, the tool's pose task gives way to three: the force along the axis
# (the press level, above), the tip held in the step's plane (axes xy) and the axis normal to the
# step; stiff (kp 800), because the contact's friction pulls at a tool that is only force
# controlled along its axis (kp 200 let the tip creep 6 mm and the axis 2° during a press).
# The gaze is dropped while pressing: the G1 has no neck, and looking down at the screw with the
# tool on it drives the waist into its pitch stop (measured: the lock engages and the robot falls
# 1 s into the first press). `wbosc experiments --only fig4` measures the tool tip, the axis and
# the force (on MuJoCo's contacts) at each screw.
name: screws
description: Place three screws on a stair with a screwgun held in the right hand; each is pressed with 10 N for 1.5 s.
robot: g1

scene:
  - {name: step, shape: box, size: [0.30, 0.80, 0.62], position: [0.40, 0.0, 0.31], rgba: [0.6, 0.6, 0.65, 1.0]}

parameters:
  screw_1: [0.30, -0.26, 0.62]          # on the step's top (z = 0.62)
  screw_2: [0.30, -0.18, 0.62]
  screw_3: [0.30, -0.10, 0.62]
  down: [3.1416, 0.0, 3.1416]           # tool axis pointing down, normal to the step

templates:                              # the press: the force along the axis, the tool held in the step's plane
  tip: {type: position, frame: right_tool, axes: xy, kp: 800.0}
  axis: {type: orientation, frame: right_tool, kp: 800.0, goal: $down}
  press: {type: force, frame: right_tool, axis: [0.0, 0.0, -1.0], ki: 5.0, damping: 60.0, before: tip,
          goal: {ramp: {from: 0.0, to: 10.0, duration: 0.3}}}

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: limits, type: joint_limits, margin: 0.05, joints: ["*_knee_joint", "waist_*", "right_shoulder_*", "right_elbow_joint", "right_wrist_*"]}
      - {name: com, type: com, kp: 400.0}
      - {name: tool, type: pose, frame: right_tool, kp: 200.0}
      - {name: gaze, type: gaze, kp: 30.0}
    posture: {goal: home, kp: 50.0}

  lift:                                 # the tool up and over the step's edge first
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.18, -0.26, 0.74], rpy: $down}, duration: 1.5}}}
      - {name: gaze, goal: {ramp: {to: $screw_1, duration: 1.0}}}
    transitions:
      - {to: approach_1, when: {after: 1.5}}
  approach_1:
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.30, -0.26, 0.67], rpy: $down}, duration: 1.5}}}
      - {name: gaze, goal: $screw_1}
    transitions:
      - {to: descend_1, when: {all: [{after: 1.5}, {converged: {task: tool, error: 0.01, speed: 0.02}}]}}
    timeout: 5.0
  descend_1:
    base: approach_1
    tasks:
      - {name: tool, goal: {ramp: {to: {position: $screw_1, rpy: $down}, duration: 0.8}}}
    transitions:
      - {to: press_1, when: {after: 0.8}}
  press_1:
    base: descend_1
    remove_tasks: [tool, gaze]
    tasks:
      - {name: tip, use: tip, goal: $screw_1}
      - {name: axis, use: axis}
      - {name: press, use: press}
    transitions:
      - {to: lift_1, when: {after: 1.5}}
  lift_1:                            # straight up off the screw
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.30, -0.26, 0.67], rpy: $down}, duration: 0.6}}}
      - {name: gaze, goal: $screw_1}
    transitions:
      - {to: approach_2, when: {after: 0.8}}

  approach_2:
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.30, -0.18, 0.67], rpy: $down}, duration: 1.0}}}
      - {name: gaze, goal: {ramp: {to: $screw_2, duration: 1.0}}}
    transitions:
      - {to: descend_2, when: {all: [{after: 1.0}, {converged: {task: tool, error: 0.01, speed: 0.02}}]}}
    timeout: 4.0
  descend_2:
    base: approach_2
    tasks:
      - {name: tool, goal: {ramp: {to: {position: $screw_2, rpy: $down}, duration: 0.8}}}
    transitions:
      - {to: press_2, when: {after: 0.8}}
  press_2:
    base: descend_2
    remove_tasks: [tool, gaze]
    tasks:
      - {name: tip, use: tip, goal: $screw_2}
      - {name: axis, use: axis}
      - {name: press, use: press}
    transitions:
      - {to: lift_2, when: {after: 1.5}}
  lift_2:                            # straight up off the screw
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.30, -0.18, 0.67], rpy: $down}, duration: 0.6}}}
      - {name: gaze, goal: $screw_2}
    transitions:
      - {to: approach_3, when: {after: 0.8}}

  approach_3:
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.30, -0.10, 0.67], rpy: $down}, duration: 1.0}}}
      - {name: gaze, goal: {ramp: {to: $screw_3, duration: 1.0}}}
    transitions:
      - {to: descend_3, when: {all: [{after: 1.0}, {converged: {task: tool, error: 0.01, speed: 0.02}}]}}
    timeout: 4.0
  descend_3:
    base: approach_3
    tasks:
      - {name: tool, goal: {ramp: {to: {position: $screw_3, rpy: $down}, duration: 0.8}}}
    transitions:
      - {to: press_3, when: {after: 0.8}}
  press_3:
    base: descend_3
    remove_tasks: [tool, gaze]
    tasks:
      - {name: tip, use: tip, goal: $screw_3}
      - {name: axis, use: axis}
      - {name: press, use: press}
    transitions:
      - {to: lift_3, when: {after: 1.5}}
  lift_3:                            # straight up off the screw
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.30, -0.10, 0.67], rpy: $down}, duration: 0.6}}}
      - {name: gaze, goal: $screw_3}
    transitions:
      - {to: done, when: {after: 0.8}}

  done:
    base: stand
    tasks:
      - {name: tool, goal: {ramp: {to: {position: [0.30, -0.10, 0.70], rpy: $down}, duration: 1.0}}}
    transitions: []

initial_state: lift
terminal: [done]

# What a run must achieve (checked by `wbosc run --headless`, collected by `pytest yaml_skills/`):
# bounds are this skill's own measured values (2026-12-24) plus a margin: +50 % on errors and
# tick counts (a count of 0 stays 0), +10 % on the times states are entered. The press's error is
# the sensed force's (N): its largest is the touch-down, the rms is over the presses.
expect:
  final_state: done
  completed: true
  fell: false
  safe_mode: false
  states:                                     # entered by (s)
    press_1: {by: 4.3}
    press_2: {by: 8.8}
    press_3: {by: 13.4}
    done: {by: 16}
  tasks:                                      # m or rad (press: N)
    com: {err_max: 0.0014, err_rms: 0.00056}
    tip: {err_max: 0.0049, err_rms: 0.0028}
    axis: {err_max: 0.016, err_rms: 0.008}
    press: {err_rms: 3.6}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
  saturated_ticks: 15                         # measured 10 (6 before the tool's pose ramps were fed forward)
  joint_limit_hits: 0

# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Stand on the left foot: unload the right foot slowly, take it out of the contact set, lift it
# 4 cm, hold, put it back down and return to two feet.
# Shows: contact-set changes between states (single support), a `pose` task on a foot whose
# goals are frame references (position and orientation of the frame at state entry, plus an
# offset), `contact_force` conditions on measured forces, and `all`/`any` combinations.
# A contact cannot pull: a foot is only dropped from `contacts` once it carries a light load
# (CoM 90 % of the way over the other sole), never completely unloaded while still a contact.
name: one_foot
description: Shift onto the left foot, lift the right foot 4 cm, hold, put it down, back to two feet.
robot: g1

parameters:
  ninety_percent_left: [-0.002, -0.012, 0.68]   # CoM 90 % of the way from the feet centre to the left sole
  over_left: [0.0, 0.0, 0.68]                   # CoM right over the left sole centre
  centre: [0.03, 0.0, 0.68]                     # CoM between the feet (world)
  weight_share: 50.0                            # N: right foot load (of ~320 N) light enough to let go

states:
  two_feet:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}
    timeout: 8.0                                # nothing happens for 8 s: the skill fails

  unload_right:                                 # slow (4 s), so the load moves smoothly
    base: two_feet
    tasks:
      - name: com
        goal: {ramp: {to: {frame: left_foot, offset: $ninety_percent_left}, duration: 4.0}}
    transitions:
      - to: over_left
        when:
          all:
            - {converged: {task: com, error: 0.003, speed: 0.01}}
            - {contact_force: {contact: right_foot, below: $weight_share}}

  left_only:
    abstract: true
    base: two_feet
    contacts: [left_foot]                       # the right foot is free from here on
    tasks:                                      # lowest priority: the foot gives way first
      - {name: right_foot, type: pose, frame: right_foot, kp: 200.0}
    timeout: 4.0

  over_left:
    base: left_only                             # right foot: no goal, holds its pose at entry
    tasks:
      - {name: com, goal: {ramp: {to: {frame: left_foot, offset: $over_left}, duration: 1.0}}}
    transitions:
      - {to: lift, when: {converged: {task: com, error: 0.002, speed: 0.01}}}

  lift:
    base: left_only                             # com: kept, no goal given: stays over the sole
    tasks:
      - {name: right_foot, goal: {ramp: {to: {frame: right_foot, offset: [0.0, 0.0, 0.04]}, duration: 1.0}}}
    transitions:
      - {to: hold, when: {converged: {task: right_foot, error: 0.003, speed: 0.01}}}

  hold:                                         # foot held up; the CoM goes back to the 90 % point,
    base: left_only                             # still over the left sole, so that the right foot
    tasks:                                      # takes some load as soon as it is a contact again
      - name: com
        goal: {ramp: {to: {frame: left_foot, offset: $ninety_percent_left}, duration: 1.0}}
    transitions:
      - to: put_down
        when: {any: [{converged: {task: com, error: 0.002, speed: 0.01}}, {event: put_down}]}
        confirm: true                           # step-by-step mode: the operator says when

  put_down:                                     # straight down, 2 mm into the floor (relative to
    base: left_only                             # the foot at state entry): it lands and rests
    tasks:
      - {name: right_foot, goal: {ramp: {to: {frame: right_foot, offset: [0.0, 0.0, -0.042]}, duration: 1.5}}}
    transitions:                                # touching is not enough: at rest, and bearing load
      - {to: back_to_centre, when: {all: [{converged: {task: right_foot, error: 0.02, speed: 0.005}}, {contact_force: {contact: right_foot, above: 3.0}}]}}

  back_to_centre:
    base: two_feet                              # right foot in the contact set again
    tasks:
      - {name: com, goal: {ramp: {to: $centre, duration: 1.5}}}
    internal_forces:                            # left CoP 1.5 cm to the outside of the sole: the
      cop: {left_foot: [0.0, 0.015]}            # right foot takes load at once (with the CoP at the
                                                # sole centre its force drifts below zero: a fall)
    transitions:
      - {to: done, when: {converged: {task: com, error: 0.003, speed: 0.01}}}

  done:
    base: two_feet
    timeout: null

initial_state: unload_right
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
    over_left: {by: 4.5}
    lift: {by: 5.6}
    hold: {by: 6.7}
    put_down: {by: 7.8}
    back_to_centre: {by: 9.5}
    done: {by: 11.1}
  tasks:                                      # m or rad
    com: {err_max: 0.00065, err_rms: 9.1e-5}          # 2026-12-24, the foot's pose ramp fed forward:
    pelvis: {err_max: 0.0056, err_rms: 0.00088}       # com, pelvis 0.00043 / 6.1e-5, 0.0037 / 0.00058
    right_foot: {err_max: 0.003, err_rms: 0.00062}    # (were 0.00033 / 2.5e-5, 0.0029 / 0.00032), foot 0.0020 / 0.00041 (was 0.0099 / 0.0040)
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 8, slipping_ticks: 8}
  saturated_ticks: 0
  joint_limit_hits: 0

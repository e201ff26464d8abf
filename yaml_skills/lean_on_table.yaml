# yaml-language-server: $schema=../behaviors/skill.schema.json
#
# Lean on a moving table with both hands (seed Fig. 12, Sec. 4.1): approach the table, lay the
# backs of both hands flat on it, establish four contacts (two feet, two hands), shift the CoM
# towards the table so the hands carry part of the weight, then track a sinusoidal tension between
# the left hand and the right foot while the table top moves up and down and the CoM stays put.
# Every other internal force is regulated: the CoPs at the centres of the hands and soles, the
# normal moments at zero and the other tensions automatic (the least friction, Eq 18-30). The
# internal forces are closed on the wrenches MuJoCo senses (PI, `kp`/`ki`), and the hands move with
# the table (`on: table_top`: its velocity and acceleration enter the contact constraint).
# In a live run the table top can also be moved from the GUI / teleop keys (`teleop: true`).
# Shows: flat hand contacts on a moving support, automatic tensions with an offset, closed-loop
# internal forces, a motion started by a state (`start_motion`), `contact_force` with `for:`.
name: lean_on_table
description: Lay both hands on a table, lean on it and track a hand-foot tension while the table moves.
robot: g1
physics: {impratio: 10, noslip_iterations: 5}   # hands held on the table without creeping

scene:
  - name: table_top
    shape: box
    size: [0.5, 0.9, 0.04]
    position: [0.45, 0.0, 0.68]                  # top face at z = 0.70, front edge at x = 0.20
    mobility: mocap
    teleop: true
    rgba: [0.55, 0.4, 0.3, 1.0]
    motion: {sinusoid: {amplitude: [0.0, 0.0, 0.02], frequency: 0.6, fade_in: 1.0}}   # started by `track`

parameters:
  com_approach: [0.055, 0.0, 0.66]             # CoM a little forward and lower while the hands move
  com_lean: [0.065, 0.0, 0.66]                 # leaning: the hands carry ~25 N together
  # Back-of-hand centres (contact frames). The hands are staggered 8 cm in x: four mirror-placed
  # contacts would be coplanar, which leaves one internal force unobservable (κ ~ 1e5).
  left_up: [0.10, 0.20, 0.78]                  # above the table's front edge, close to the body
  right_up: [0.10, -0.20, 0.78]
  left_above: [0.38, 0.17, 0.73]               # 3 cm above the table top
  right_above: [0.30, -0.17, 0.73]
  left_down: [0.38, 0.17, 0.69]                # 1 cm into the table: pressed until it is felt
  right_down: [0.30, -0.17, 0.69]
  hand_flat: [0.0, 0.0, 0.0]                   # contact frame level with the world: hand flat, fingers forward

templates:
  left_hand: {type: position, frame: "contact:left_hand_flat", kp: 200.0}
  right_hand: {type: position, frame: "contact:right_hand_flat", kp: 200.0}
  left_hand_ori: {type: orientation, frame: "contact:left_hand_flat", kp: 200.0}
  right_hand_ori: {type: orientation, frame: "contact:right_hand_flat", kp: 200.0}

states:
  stand:
    abstract: true
    contacts: [left_foot, right_foot]
    tasks:
      - {name: com, type: com, kp: 400.0}
      - {name: pelvis, type: orientation, frame: pelvis, goal: [0, 0, 0], kp: 400.0}
    posture: {goal: home, kp: 50.0}

  raise:                                         # hands up and turned flat, clear of the table edge
    base: stand
    tasks:
      - {name: com, goal: {ramp: {to: $com_approach, duration: 1.6}}}
      - level:
          - {use: left_hand, name: left_hand, goal: {ramp: {to: $left_up, duration: 1.6}}}
          - {use: right_hand, name: right_hand, goal: {ramp: {to: $right_up, duration: 1.6}}}
      - level:
          - {use: left_hand_ori, name: left_hand_ori, goal: {ramp: {to: $hand_flat, duration: 1.6}}}
          - {use: right_hand_ori, name: right_hand_ori, goal: {ramp: {to: $hand_flat, duration: 1.6}}}
    transitions:
      - {to: reach, when: {after: 1.8}}

  reach:                                         # over the table
    base: raise
    tasks:
      - {name: com, goal: null}
      - {name: left_hand, goal: {ramp: {to: $left_above, duration: 1.2}}}
      - {name: right_hand, goal: {ramp: {to: $right_above, duration: 1.2}}}
      - {name: left_hand_ori, goal: null}
      - {name: right_hand_ori, goal: null}
    transitions:
      - {to: lower, when: {after: 1.4}}

  lower:                                         # down until both hands feel the table
    base: reach
    tasks:
      - {name: left_hand, goal: {ramp: {to: $left_down, duration: 1.0}}}
      - {name: right_hand, goal: {ramp: {to: $right_down, duration: 1.0}}}
    transitions:
      - to: lean
        when: {all: [{contact_force: {contact: left_hand_flat, above: 5.0, for: 0.02}},
                     {contact_force: {contact: right_hand_flat, above: 5.0, for: 0.02}}]}
    timeout: 2.0

  lean:                                          # four contacts; the CoM moves towards the table
    base: stand
    contacts:
      - left_foot
      - right_foot
      - {name: left_hand_flat, on: table_top}
      - {name: right_hand_flat, on: table_top}
    tasks:
      - {name: com, goal: {ramp: {to: $com_lean, duration: 1.2}}}
    internal_forces:
      tensions: auto                             # least friction; CoPs centred, normal moments zero
      kp: 0.3
      ki: 30.0
      blend: 0.5                                 # from the forces sensed at touch-down
    transitions:
      - {to: track, when: {after: 1.8}}

  track:                                         # the table moves; a hand-foot tension oscillates
    base: lean
    start_motion: table_top
    tasks:
      - {name: com, goal: null}                  # hold the CoM where the lean left it
    internal_forces:
      tensions:
        auto: true
        left_hand_flat-right_foot: {sinusoid: {center: 0.0, amplitude: 6.0, frequency: 0.5, fade_in: 1.0}}
    transitions:
      - {to: done, when: {after: 4.0}}           # `wbosc bench --scenario four-contacts` runs it longer

  done:                                          # the tension offset back to zero; the table keeps moving
    base: track
    internal_forces:
      tensions: {left_hand_flat-right_foot: {ramp: {to: 0.0, duration: 1.0}}}   # replaces the sinusoid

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
    reach: {by: 2}
    lower: {by: 3.6}
    lean: {by: 4.3}
    track:
      by: 6.3
      internal_forces:                        # the left hand-right foot sinusoid, sensed (N)
        tension:right_foot-left_hand_flat: {err_rms: 0.069}
    done: {by: 10.7}
  tasks:                                      # m or rad
    com: {err_max: 0.00042, err_rms: 4.3e-5}
    pelvis: {err_max: 0.00075, err_rms: 9.3e-5}
    left_hand: {err_max: 0.0084, err_rms: 0.0018}
    right_hand: {err_max: 0.0084, err_rms: 0.0017}
    left_hand_ori: {err_max: 0.52, err_rms: 0.21}
    right_hand_ori: {err_max: 0.52, err_rms: 0.21}
  contacts:
    left_foot: {lost_ticks: 0, slipping_ticks: 0}
    right_foot: {lost_ticks: 0, slipping_ticks: 0}
    left_hand_flat: {lost_ticks: 0, slipping_ticks: 0}
    right_hand_flat: {lost_ticks: 111, slipping_ticks: 107}
  saturated_ticks: 0
  joint_limit_hits: 0

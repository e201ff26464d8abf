# lean_on_table.yaml over the table's motion: amplitude (m, vertical) x frequency (Hz) of the
# table top the hands rest on. Where does the hand-foot tension tracking break, and why?
# A case passes when the robot stays up, completes, and the sinusoidal tension between the left
# hand and the right foot is tracked within 0.1 N rms (sensed on MuJoCo's contacts) while the
# table moves (state `track`; 0.002 N at the skill's own ±2 cm / 0.6 Hz). The maps show that
# error (rms, and max: the max includes the state's first second, when the table starts moving)
# and the right hand's friction margin (negative: the hand slides on the table).
#   wbosc sweep yaml_skills/sweeps/lean_table_motion.yaml --jobs 2
skill: ../lean_on_table.yaml
description: lean_on_table.yaml's tension tracking over the table's motion amplitude x frequency
sweep:
  grid:
    support.amplitude: [0.01, 0.02, 0.03, 0.04]
    support.frequency: [0.4, 0.6, 0.8, 1.0]
  set: {support.object: table_top}
  maps:
    - {x: support.amplitude, y: support.frequency, figure: internal_forces_in_state.track.tension:right_foot-left_hand_flat.err_rms}
    - {x: support.amplitude, y: support.frequency, figure: internal_forces_in_state.track.tension:right_foot-left_hand_flat.err_max}
    - {x: support.amplitude, y: support.frequency, figure: contacts.right_hand_flat.friction_margin_min}
expect:
  fell: false
  completed: true
  states:
    track: {internal_forces: {tension:right_foot-left_hand_flat: {err_rms: 0.1}}}

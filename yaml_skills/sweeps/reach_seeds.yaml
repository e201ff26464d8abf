# reach.yaml from 100 starts: every joint that carries no contact (waist, arms) starts within
# 0.05 rad of home, one seed per case. A case passes when the hand reaches the box (state `hold`,
# entered only when the hand converged within 1 cm), the skill completes at home, and nothing
# falls, saturates or hits a joint stop.
#   wbosc sweep yaml_skills/sweeps/reach_seeds.yaml --jobs 2
skill: ../reach.yaml
description: reach.yaml from 100 perturbed starts
sweep:
  grid:
    seed: {range: [0, 100]}
expect:
  fell: false
  completed: true
  final_state: home
  states: {hold: true}
  saturated_ticks: 0
  joint_limit_hits: 0

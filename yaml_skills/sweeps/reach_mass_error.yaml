# reach.yaml with the controller's model wrong by -10 % to +10 % in every link's mass (the
# simulated robot is unchanged: e = 0.1 means the model believes the robot 10 % heavier than it
# is). A case passes when the skill still completes without a fall, the hand reaching the box.
# The table says how much the balance (CoM error) and the reach suffer.
#   wbosc sweep yaml_skills/sweeps/reach_mass_error.yaml --jobs 2
skill: ../reach.yaml
description: reach.yaml with a model mass error of -10 % to +10 %
sweep:
  grid:
    mass_error: [-0.1, -0.05, 0.0, 0.05, 0.1]
expect:
  fell: false
  completed: true
  final_state: home
  states: {hold: true}

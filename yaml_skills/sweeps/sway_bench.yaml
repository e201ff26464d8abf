# Sweep throughput benchmark: 200 seeded starts of sway.yaml's first 5 s (its sway). Each case
# passes when the robot stays up without the safety monitor stepping in.
#   wbosc sweep yaml_skills/sweeps/sway_bench.yaml --jobs 1 --json    # then --jobs 2
skill: ../sway.yaml
description: 200 seeded 5 s runs of sway.yaml (throughput of wbosc sweep)
sweep:
  grid:
    seed: {range: [0, 200]}
  duration: 5.0
expect:
  fell: false
  safe_mode: false

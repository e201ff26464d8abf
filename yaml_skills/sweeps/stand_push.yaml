# The largest push stand.yaml survives, per direction: a 0.1 s push on the pelvis 1 s into the run
# (while the CoM moves over the left foot), forward, backward, left and right, 10 to 200 N.
# The controller is not told: the push acts on the simulated plant only. A case passes when the
# robot does not fall and the skill still completes (its tracking bounds are the nominal run's
# and do not apply under a push).
#   wbosc sweep yaml_skills/sweeps/stand_push.yaml --jobs 2
skill: ../stand.yaml
description: the largest 0.1 s pelvis push stand.yaml survives, per direction
sweep:
  grid:
    push.direction: [forward, backward, left, right]
    push.magnitude: [10, 20, 30, 40, 50, 60, 80, 100, 130, 160, 200]   # N: impulses of 1 to 20 N s
  set: {push.body: pelvis, push.start: 1.0, push.duration: 0.1}
  maps:
    - {x: push.magnitude, y: push.direction, figure: tasks.com.err_max}
expect:
  fell: false
  safe_mode: false
  completed: true

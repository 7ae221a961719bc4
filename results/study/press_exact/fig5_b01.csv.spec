{
  "axes": [
    [
      "run.press_speed",
      [
        0.0,
        0.01,
        0.1
      ]
    ],
    [
      "replica",
      [
        0,
        1,
        2,
        3,
        4,
        5,
        6,
        7
      ]
    ]
  ],
  "base": {
    "box": {
      "gravity": 1.0,
      "height": 1.8,
      "lx": 90.01,
      "ly": 4.65
    },
    "drive": {
      "amp": 0.29,
      "beta": 0.1,
      "omega": 10.0,
      "profile": "parabolic"
    },
    "grain_grain": {
      "mu_d": 0.1,
      "mu_s": 0.17,
      "rn": 0.91,
      "rt": 0.91
    },
    "grain_wall": {
      "mu_d": 0.1,
      "mu_s": 0.17,
      "rn": 0.91,
      "rt": 0.91
    },
    "grains": {
      "init_speed": 1.0,
      "init_spin": 0.0,
      "n": 410,
      "seed": 1
    },
    "run": {
      "chatter_window": 1e-9,
      "checkpoint_every": 0,
      "periods": 100.0,
      "press_speed": 0.1,
      "samples_per_period": 1,
      "snapshot_every": 0,
      "strip_width": 1.0,
      "tc": 0.00001,
      "warmup": 30.0,
      "xyz_every": 0
    },
    "title": "Parabolic β = 0.1, Γ = 29"
  },
  "blocks": 10,
  "max_events_per_point": 400000000,
  "monolayer_density": 1.054,
  "same_seed": true,
  "seed": 5,
  "shard": null,
  "y_strips": false
}
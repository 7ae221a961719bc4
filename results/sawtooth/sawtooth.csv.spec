{
  "axes": [],
  "base": {
    "box": {
      "gravity": 0.0,
      "height": 1.9,
      "lx": 40.0,
      "ly": 40.0
    },
    "drive": {
      "profile": "sawtooth",
      "v0_wall": 1.0
    },
    "grain_grain": {
      "mu_d": 0.1,
      "mu_s": 0.1,
      "rn": 0.7,
      "rt": 0.7
    },
    "grain_wall": {
      "mu_d": 0.1,
      "mu_s": 0.1,
      "rn": 0.999,
      "rt": 0.999
    },
    "grains": {
      "init_speed": 1.0,
      "init_spin": 0.0,
      "n": 1732,
      "seed": 1
    },
    "run": {
      "chatter_window": 1e-9,
      "checkpoint_every": 0,
      "periods": 1000.0,
      "press_speed": 0.01,
      "samples_per_period": 1,
      "snapshot_every": 10,
      "strip_width": 1.0,
      "tc": 0.00001,
      "warmup": 700.0,
      "xyz_every": 0
    }
  },
  "blocks": 10,
  "max_events_per_point": null,
  "monolayer_density": 1.054,
  "seed": 1,
  "shard": null,
  "y_strips": true
}
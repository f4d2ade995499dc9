stages:
  geometry:
    cmd: python pipeline/geometry.py --params params.yaml --arch data/geometry/arch.json --figure reports/figures/arch.png
    deps:
      - pipeline/geometry.py
      - pipeline/_cli.py
      - src/guidewire/__init__.py
      - src/guidewire/config.py
      - src/guidewire/io.py
      - src/guidewire/geometry
      - src/guidewire/recording
      - src/guidewire/reports
    params:
      - geometry
    outs:
      - data/geometry/arch.json
      - reports/figures/arch.png:
          cache: false

  train:
    foreach: ${controllers}
    do:
      cmd: >-
        python pipeline/train.py --controller ${key} --params params.yaml --arch data/geometry/arch.json
        --runs data/train_runs --models data/models --model-dir data/models/${key}
        --curve reports/curves/${key}.csv --metrics reports/metrics/train_${key}.json
        --timing reports/timing/train_${key}.json
      deps:
        - pipeline/train.py
        - pipeline/_cli.py
        - data/geometry/arch.json
        - src/guidewire/__init__.py
        - src/guidewire/config.py
        - src/guidewire/rewards.py
        - src/guidewire/control
        - src/guidewire/env
        - src/guidewire/geometry
        - src/guidewire/sim
      params:
        - seed
        - sim
        - env
        - sac
        - train
        - controllers.${key}
      outs:
        - data/models/${key}:
            cache: false
        - reports/timing/train_${key}.json:
            cache: false
      metrics:
        - reports/metrics/train_${key}.json:
            cache: false
      plots:
        - reports/curves/${key}.csv:
            cache: false
            x: step
            y: success_rate

  evaluate:
    foreach: ${controllers}
    do:
      cmd: >-
        python pipeline/evaluate.py --controller ${key} --params params.yaml --arch data/geometry/arch.json
        --model data/models/${key}/best.zip --mcap data/rollouts/${key}.mcap --rrd data/rollouts/${key}.rrd
      deps:
        - pipeline/evaluate.py
        - pipeline/_cli.py
        - data/geometry/arch.json
        - data/models/${key}
        - src/guidewire/__init__.py
        - src/guidewire/config.py
        - src/guidewire/rewards.py
        - src/guidewire/control
        - src/guidewire/env
        - src/guidewire/geometry
        - src/guidewire/sim
        - src/guidewire/recording
      params:
        - seed
        - sim
        - env
        - evaluate
        - controllers.${key}
      outs:
        - data/rollouts/${key}.mcap
        - data/rollouts/${key}.rrd

  evaluate_heuristic:
    cmd: >-
      python pipeline/evaluate.py --controller heuristic --params params.yaml --arch data/geometry/arch.json
      --mcap data/rollouts/heuristic.mcap --rrd data/rollouts/heuristic.rrd
    deps:
      - pipeline/evaluate.py
      - pipeline/_cli.py
      - data/geometry/arch.json
      - src/guidewire/__init__.py
      - src/guidewire/config.py
      - src/guidewire/rewards.py
      - src/guidewire/control
      - src/guidewire/env
      - src/guidewire/geometry
      - src/guidewire/sim
      - src/guidewire/recording
    params:
      - seed
      - sim
      - env
      - evaluate
    outs:
      - data/rollouts/heuristic.mcap
      - data/rollouts/heuristic.rrd

  criteria:
    cmd: >-
      python pipeline/criteria.py --log baseline=data/rollouts/baseline.mcap --log quality=data/rollouts/quality.mcap
      --log heuristic=data/rollouts/heuristic.mcap --metrics reports/criteria.json
      --table-md reports/table1.md --table-csv reports/table1.csv
    deps:
      - pipeline/criteria.py
      - pipeline/_cli.py
      - src/guidewire/__init__.py
      - src/guidewire/config.py
      - src/guidewire/io.py
      - src/guidewire/criteria.py
      - src/guidewire/geometry
      - src/guidewire/reports
      - src/guidewire/recording
      - data/rollouts/baseline.mcap
      - data/rollouts/quality.mcap
      - data/rollouts/heuristic.mcap
    metrics:
      - reports/criteria.json:
          cache: false
    outs:
      - reports/table1.md:
          cache: false
      - reports/table1.csv:
          cache: false

  figures:
    cmd: >-
      python pipeline/figures.py --arch data/geometry/arch.json
      --curve baseline=reports/curves/baseline.csv --curve quality=reports/curves/quality.csv
      --train-metrics baseline=reports/metrics/train_baseline.json
      --train-metrics quality=reports/metrics/train_quality.json
      --log baseline=data/rollouts/baseline.mcap --log quality=data/rollouts/quality.mcap
      --learning-curves reports/figures/learning_curves.png --trajectories reports/figures/trajectories.png
      --comparison data/rollouts/comparison.rrd --params params.yaml
    deps:
      - pipeline/figures.py
      - pipeline/_cli.py
      - src/guidewire/__init__.py
      - src/guidewire/config.py
      - src/guidewire/io.py
      - src/guidewire/geometry
      - src/guidewire/reports
      - src/guidewire/criteria.py
      - src/guidewire/recording
      - data/geometry/arch.json
      - reports/curves/baseline.csv
      - reports/curves/quality.csv
      - reports/metrics/train_baseline.json
      - reports/metrics/train_quality.json
      - data/rollouts/baseline.mcap
      - data/rollouts/quality.mcap
    params:
      - sim.wire_diameter_mm
      - env.target_threshold_mm
    outs:
      - reports/figures/learning_curves.png:
          cache: false
      - reports/figures/trajectories.png:
          cache: false
      - data/rollouts/comparison.rrd

  foxglove_layout:
    cmd: >-
      python pipeline/foxglove_layout.py --params params.yaml --arch data/geometry/arch.json
      --layout foxglove/layout.json
    deps:
      - pipeline/foxglove_layout.py
      - pipeline/_cli.py
      - data/geometry/arch.json
      - src/guidewire/__init__.py
      - src/guidewire/config.py
      - src/guidewire/io.py
      - src/guidewire/geometry
      - src/guidewire/recording
    params:
      - sim.max_translation_mm_s
      - sim.max_rotation_rad_s
    outs:
      - foxglove/layout.json:
          cache: false

plots:
  - learning_curves:
      template: linear
      x: step
      y:
        reports/curves/baseline.csv: success_rate
        reports/curves/quality.csv: success_rate
      title: Success rate during training (paper Fig. 2)
      x_label: environment steps
      y_label: success rate

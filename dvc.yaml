stages:
  geometry:
    cmd: python pipeline/geometry.py --params params.yaml --arch data/geometry/arch.json --figure reports/figures/arch.png
    deps:
      - pipeline/geometry.py
      - pipeline/_cli.py
      - src/guidewire/config.py
      - src/guidewire/geometry
      - src/guidewire/reports/figures.py
    params:
      - geometry
    outs:
      - data/geometry/arch.json
      - reports/figures/arch.png:
          cache: false

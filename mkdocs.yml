site_name: constrained-control
site_description: Control of systems with constraints, after M. Bak (DTU, 2000)
docs_dir: docs
site_dir: build/site
theme:
  name: material
nav:
  - Home: index.md
  - User guide:
      - Timing: timing.md
      - Conventions: conventions.md
      - Anti-windup: awbt.md
      - Predictive control: mpc.md
      - Infeasibility policy: infeasibility.md
      - Nonlinear methods: nonlinear.md
      - Robot: robot.md
      - Trajectory control: trajectory.md
      - Scenario files: scenarios.md
      - Sweeps: sweeps.md
      - Reliability: reliability.md
      - Command line: cli.md
      - Report: report.md
  - API reference:
      - Core: api/core.md
      - Simulation: api/sim.md
      - Anti-windup: api/awbt.md
      - Predictive control: api/mpc.md
      - Nonlinear: api/nonlinear.md
      - Robot: api/robot.md
      - Trajectory: api/trajectory.md
      - Scenario files: api/config.md
      - Sweeps: api/sweep.md
      - Reliability: api/reliability.md
      - Studies: api/studies.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            members_order: source

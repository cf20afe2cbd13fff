# Table of contents (sphinx-external-toc, jupyter-book format). Chapters are MyST Markdown notebooks.
format: jb-book
root: preface
parts:
  - caption: "Part I. Omrčen & Nemec 2002: the knee robot"
    numbered: true
    chapters:
      - file: conventions
      - file: wrench
      - file: payload
      - file: tcp
      - file: knee_experiment
      - file: knee_control
      - file: digitising
      - file: acl
  - caption: "Part II. Szigeti, Herke & Tóth 2020: the arm in a rehabilitation robot"
    numbered: true
    chapters:
      - file: arm_setup
      - file: arm_plane
      - file: arm_space
      - file: arm_streams
      - file: arm_recorded
  - caption: Back matter
    chapters:
      - file: notation
      - file: reproducing
      - file: errata
      - file: references
  - caption: Library reference
    chapters:
      - file: api/index
        sections:
          - file: api/spatial
          - file: api/calibration
          - file: api/estimation
          - file: api/knee
          - file: api/limb
          - file: api/mocap
          - file: api/studies
          - file: api/sim
          - file: api/viz
          - file: api/derivations
          - file: api/commands

format: jb-book
root: book/intro
parts:
  - caption: Background
    chapters:
      - file: notebooks/01_nr_background
      - file: notebooks/02_flatness
  - caption: Main results
    chapters:
      - file: notebooks/03_root_loci
      - file: notebooks/04_convergence
      - file: notebooks/05_equivalence
  - caption: Vehicle examples and simulations
    chapters:
      - file: notebooks/06_unicycle
      - file: notebooks/07_bicycle
  - caption: Beyond the paper
    chapters:
      - file: notebooks/08_sweeps
      - file: notebooks/09_performance
  - caption: Your own flat system
    chapters:
      - file: notebooks/10_own_system
      - file: notebooks/11_kinematic_car
      - file: notebooks/12_pvtol
      - file: notebooks/13_trailer
  - caption: Real conditions
    chapters:
      - file: notebooks/14_real_conditions
  - caption: Against the usual trackers
    chapters:
      - file: notebooks/15_comparison
  - caption: Others' code
    chapters:
      - file: notebooks/18_findings
  - caption: Errata
    chapters:
      - file: notebooks/16_errata
  - caption: Appendix
    chapters:
      - file: notebooks/17_appendix_p_alpha
  - caption: Back matter
    chapters:
      - file: book/api
      - file: book/references
      - file: book/status

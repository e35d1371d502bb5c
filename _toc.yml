format: jb-book
root: book/intro
parts:
  - caption: Background
    chapters:
      - file: notebooks/01_nr_background
      - file: notebooks/04_flatness
  - caption: Main results
    chapters:
      - file: notebooks/03_root_loci
      - file: notebooks/05_convergence
      - file: notebooks/06_equivalence
  - caption: Vehicle examples and simulations
    chapters:
      - file: notebooks/07_unicycle
      - file: notebooks/08_bicycle
  - caption: Beyond the paper
    chapters:
      - file: notebooks/10_sweeps
      - file: notebooks/11_performance
  - caption: Your own flat system
    chapters:
      - file: notebooks/15_own_system
      - file: notebooks/12_kinematic_car
      - file: notebooks/13_pvtol
      - file: notebooks/14_trailer
  - caption: Real conditions
    chapters:
      - file: notebooks/16_real_conditions
  - caption: Against the usual trackers
    chapters:
      - file: notebooks/17_comparison
  - caption: Errata
    chapters:
      - file: notebooks/09_errata
  - caption: Appendix
    chapters:
      - file: notebooks/02_appendix_p_alpha
  - caption: Back matter
    chapters:
      - file: book/api
      - file: book/references
      - file: book/status

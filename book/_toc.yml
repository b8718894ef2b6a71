format: jb-book
root: book/intro
chapters:
  - file: book/executed/01_platforms
  - file: book/executed/02_synthesis
  - file: book/executed/03_labelling
  - file: book/executed/04_filtering_stats
  - file: book/executed/05_meta_training
  - file: book/executed/06_ppo_adaptation
  - file: book/executed/07_robustness
  - file: book/executed/08_ablations
  - file: book/executed/09_released
  - file: book/executed/10_claims
  - file: book/executed/11_beyond
  - file: book/executed/12_across_seeds
  - file: book/api
  - file: book/deviations
  - file: book/scale
  - file: book/provenance

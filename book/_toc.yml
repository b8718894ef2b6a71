format: jb-book
root: book/intro
chapters:
  - file: book/executed/01_platforms
  - file: book/executed/02_synthesis

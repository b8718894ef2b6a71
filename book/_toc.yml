format: jb-book
root: book/intro
chapters:
  - file: book/executed/01_platforms

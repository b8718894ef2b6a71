"""What each chapter's prose says it found, as one typed record per chapter: every number and
phrase of its "Findings", computed from the chapter's tables by one tested function, so that a
notebook only narrates (`chapter.glue_names` turns a record into the names its prose pastes).
One module per chapter: dataset (03, 04), meta (05), rl (06), robustness (07), ablations (08),
released (09), beyond (11)."""

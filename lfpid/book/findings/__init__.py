"""What each chapter's prose says it found, as one typed record per chapter: every number and
phrase of its "Findings", computed from the chapter's tables by one tested function, so that a
notebook only narrates (`chapter.glue_names` turns a record into the names its prose pastes).
One module per chapter: platforms (01), synthesis (02), dataset (03, 04), meta (05), rl (06),
robustness (07), ablations (08), released (09), claims (10), beyond (11); the page across seeds
keeps its own in `replication`."""

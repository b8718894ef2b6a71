"""The book's wing: what turns the method's measurements into the reproducibility book.

The method (`lfpid.robots` ... `lfpid.transfer`) knows nothing of it; every import goes from this
wing into the method, never back. It holds the claims ledger (`ledger`), built from the paper's
claims (`claims`), the rule that judges each (`claimrules`, of the kinds in `rules` and
`qualifiers`), each claim's measured value (`measured`) and the paper's own arithmetic
(`consistency`); the ledger across seeds (`replication`); the budget table (`costs`); the helper
every chapter opens with (`chapter`) and the words its prose takes from its measurements
(`phrases`); the pipeline that executes the chapters (`runner`, run as ``python -m lfpid.book``);
the provenance page (`provenance`); and the chapters' figures (`plots`, `transferplot`), which
only draw what the method computed.
"""

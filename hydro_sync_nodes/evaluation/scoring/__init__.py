"""Scoring of one recorded run: bag or run log -> trace (trace, bagtrace) -> scores (score), the tables of
``hydrosync score`` and cross-bag groups (score_tables, group), finite-time and estimator checks, smoothness, the
ARC estimates and the plots."""

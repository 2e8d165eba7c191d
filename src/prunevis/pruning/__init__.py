"""The pruning engine: measurements, severity bands, LTR and MLD, selection criteria, the pruning session and
pruning plans for robots (numpy only: no Qt, no GL)."""

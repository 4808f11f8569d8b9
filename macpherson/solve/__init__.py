"""Stage 3, solve: the one batched assembly, the one Newton (KKT, LU) and the sweep over travel."""

"""Pictures of runs: episode videos, training curves (the paper's Fig. 4) and evaluation bars (Fig. 5)."""

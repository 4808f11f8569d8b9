"""Stage 6, analysis: reliability over travel, tolerance allocation, Sobol indices, quality
figures, the study and the batch of variants.
"""

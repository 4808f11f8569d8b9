"""Stage 5, sensitivity: exact design sensitivities of the characteristics (eq. 15, direct
differentiation) and perturbed designs.
"""

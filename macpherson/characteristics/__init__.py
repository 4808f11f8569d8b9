"""Stage 4, characteristics: what is read off an equilibrium (toe, camber, caster, ...), with
their exact gradients.
"""

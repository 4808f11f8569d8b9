"""Stage 2, model: the Pinocchio model of a suspension (tree, loop closures, elements, design
variables) built from a spec; :func:`~macpherson.model.model.build_model`, ``create_data()``.
"""

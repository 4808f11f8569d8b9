"""K&C rig events beyond parallel travel: steering, loads, compliance matrix, instant-screw
geometry."""

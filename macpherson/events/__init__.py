"""Stage 6, events: K&C rig events beyond parallel travel: steering (:mod:`.steering`), static
loads (:mod:`.loads`), the compliance matrix (:mod:`.compliance`) and the K&C summary
(:mod:`.summary`). The instant-screw geometry is a characteristic
(:mod:`macpherson.characteristics.screw`); vehicle data are a description
(:mod:`macpherson.description.vehicle`)."""

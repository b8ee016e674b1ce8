"""magdrag truth models: orbits, relative motion, field, atmosphere, drag, attitude, sensors.

The composed plant the SIL harness drives is sim.plant.FormationPlant; docs/sim.md
describes every model, its frames and its validity limits.
"""

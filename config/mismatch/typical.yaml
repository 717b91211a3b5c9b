# The `typical` mismatch between a machine and its model (hydro_sim.mismatch): what an engineer
# meets when a nominal data sheet model meets the machine — entrained air lowers the effective bulk
# modulus, a valve's flow gain is below its catalogue value, seals and bearings add friction, the
# payload is heavier than written down. The values are round numbers of that kind (ASSUMED; no seed
# gives a measured mismatch), applied to the plant only.
description: "β −30 %, valve flow gain −15 %, friction ×2, payload +20 %"
mismatch:
  bulk_modulus: -30%
  valve_flow_gain: -15%
  friction: x2
  payload_mass: +20%

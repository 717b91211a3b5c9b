# No mismatch: the machine is the model (the ideal rig's setting).
description: "the machine is the model"
mismatch: {}

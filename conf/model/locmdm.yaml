# Loc-MDM: MDM + the 6-d believed pose in the start frame, used naively.
# The network's shape: objdis.policy.models.ModelSpec's defaults (the profiles size it).
name: locmdm

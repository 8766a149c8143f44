# ArmPointNav: MDM + the GT |target - hand| (perfect location; a reference point, not a fair rival).
# The network's shape: objdis.policy.models.ModelSpec's defaults (the profiles size it).
name: armpointnav

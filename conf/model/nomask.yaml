# No-Mask baseline: depth + RGB + the query feature (no mask channel).
# The network's shape: objdis.policy.models.ModelSpec's defaults (the profiles size it).
name: nomask

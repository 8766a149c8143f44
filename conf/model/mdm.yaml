# Mask-Driven Model: depth + RGB + mask + query.
# The network's shape: objdis.policy.models.ModelSpec's defaults (the profiles size it).
name: mdm

# m-VOLE: MDM + the object location estimator's |hand - estimate| (the paper's model).
# objdis.policy.models.ModelSpec's defaults, its name (mvole) included; the profiles size the network.

"""objdis's config schema (the settings dataclasses' defaults) in Hydra's ConfigStore.

Hydra imports every module of the ``hydra_plugins`` namespace when it starts, before it composes anything, in
every process that composes conf/ (objdis.config.load_config, the Hydra app behind `objdis ablate`, its
launchers' workers): this one registers what conf/config.yaml's defaults list composes first (objdis.cli.schema).
"""

try:
    from objdis.cli.schema import register
except ImportError as e:  # Hydra's scanner would turn an ImportError into a warning and compose without the schema
    raise RuntimeError(f"objdis's config schema could not be imported: {e}") from e

register()

# @package perception.corruption
# No corruption: objdis.perception.corruption.MaskCorruption's defaults (kind none).

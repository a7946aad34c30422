"""Library functions behind the commands that are not studies: simulate, modes, the thesis's reference runs and stability, measured targets from a dataset."""

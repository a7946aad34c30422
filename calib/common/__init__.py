"""What every folder of calib uses: resource limits, progress, the engine of independent jobs and its sessions, the one door to Optuna's private names."""

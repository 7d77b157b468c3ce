"""The camera positioning FMU of the Intelligent Space: measured pose, link losses, odometry fallback."""

"""Building our FMUs: pythonfmu build, FMI units, the pythonfmu exit fix, the host environment."""

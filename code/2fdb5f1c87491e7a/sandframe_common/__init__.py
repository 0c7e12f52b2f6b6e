"""What the soil core, the frame core and the master share: input validation, the base-motion
closed forms, the record reader, the parameter tables' machinery, and the guarded pythonfmu
slave base (``fmi_slave``, the only module here that imports an FMI library)."""

"""FMI 2.0 Co-Simulation FMUs of shellbody's flexible shells (installed as ``shellbody.fmu``)."""

"""System identification of the DMR: the robot's constants from a recorded experiment.

Pure numpy/scipy (no ROS): excitation design lives in core/references/excitation.py; here the data
(data.py), what is estimated (quantities.py), the plant over segments (shooting.py), the fit
(fit.py), what the data determine (identifiability.py), the whole procedure (procedure.py)
and what is reported (report.py). The command is commands/identify.py.
"""

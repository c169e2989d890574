"""System identification: from a real rig's recordings to a model file the env loads.

* :mod:`~pendubot_gym.sysid.recordings` -- CSV layouts (column mapping, angle conventions), load,
  write, record an env episode;
* :mod:`~pendubot_gym.sysid.replay` -- simulate many windows of many recordings in one batched
  kernel call (jittered sample times, torques on both joints);
* :mod:`~pendubot_gym.sysid.identify` -- filtered derivatives, inverse-dynamics least squares,
  outer search of the nonlinear friction shapes and the actuation delay, simulation-error
  refinement, uncertainty;
* :mod:`~pendubot_gym.dynamics.model_file` -- the YAML model file (``params`` + ``friction``) that
  ``gym.make`` loads.
"""

from pendubot_gym.sysid.recordings import LAYOUTS, Layout, Recording, load_recording, record_episode, write_recording

__all__ = ["LAYOUTS", "Layout", "Recording", "load_recording", "record_episode", "write_recording"]

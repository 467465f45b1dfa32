"""Noise-NCA texture synthesis with selectable Runge-Kutta solvers.

Flat modules, one purpose each (tests/test_package_layout.py keeps them free of import cycles
and under 400 lines): ``model`` (the NCA and its field), ``alignment`` (the perception angle
maps), ``tableaux`` (the solvers as Butcher tableaux and embedded pairs), ``solvers`` (the one
Runge-Kutta executor and adaptive stepping), ``noise`` (the seeded initial state shared with
the browser), ``vgg`` and ``loss`` (the texture loss); training: ``train`` (batched training),
``train_config``, ``training_run``, ``training_step``, ``checkpoint_format``,
``train_outputs``, ``run_events``; evaluation: ``evaluate`` (orchestration), ``eval_config``,
``eval_runners``, ``eval_models``, ``eval_cache``, ``eval_results``; ``study``,
``model_format`` / ``onnx_field`` (export), ``migrate`` (older model folders) and
``checkpoint_import``.
"""

__version__ = "0.1.0"

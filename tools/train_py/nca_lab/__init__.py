"""Noise-NCA texture synthesis with selectable Runge-Kutta solvers.

Flat modules, one purpose each: ``model`` (the NCA and its field), ``alignment`` (the
perception angle maps), ``solvers`` (Butcher tableaux and the one executor), ``noise`` (the
seeded initial state shared with the browser), ``vgg`` and ``loss`` (the texture loss),
``train``, ``evaluate``, ``study``, ``model_format`` / ``onnx_field`` (export), ``migrate``
(older model folders) and ``checkpoint_import``.
"""

__version__ = "0.1.0"

"""PSP stage: luminescence images -> markers -> registration -> pressure -> C_P maps.

Pure numpy/OpenCV functions on arrays; :mod:`pipeline.io.psp` reads the images.
"""

"""The file layer: grasp files (read, write, TOML), typed field readers, the sweep store.

:mod:`~pingrasp.io.grasp_reader` and :mod:`~pingrasp.io.grasp_writer` (grasp files, see
``docs/grasp_file.md``), :mod:`~pingrasp.io.toml_writer` (the TOML emitter),
:mod:`~pingrasp.io.fields` (typed readers of parsed TOML values) and
:mod:`~pingrasp.io.sweep_store` (a sweep's CSV rows and metadata). It imports the model
and stability layers, never the design layer above it.
"""

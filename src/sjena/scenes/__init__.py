"""Scenes from files and by name: the built-in scenes (``shadows``, ``cubes``, ``sun``,
``lamp``, shipped also as TOML files beside this module) and the TOML scene-file loader.

Sits above the scene model (sjena.scene) and beside the model loaders (sjena.assets).
"""

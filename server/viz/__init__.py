"""The live 3D view of a walk (viser) and its offline exports.

Modules, in dependency order: :mod:`~server.viz.poses` (joint angles → node transforms),
:mod:`~server.viz.track` (a walk sampled in time), :mod:`~server.viz.geometry` (terrain
solids, hip trail) — numpy only — then :mod:`~server.viz.scene` (the viser scene),
:mod:`~server.viz.panel` (GUI), :mod:`~server.viz.playback` (per-client playback),
:mod:`~server.viz.export` (``.viser`` / HTML), :mod:`~server.viz.service` (the service the
app runs) and :mod:`~server.viz.routes` (its HTTP routes).
"""

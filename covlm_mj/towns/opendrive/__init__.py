"""OpenDRIVE (.xodr) import: CARLA's towns (and any RHT OpenDRIVE map) as town files.

:mod:`.xodr` reads and checks the XML, :mod:`.planview` evaluates the plan-view geometry, :mod:`.lanes`
flattens lanes into strips and builds the lane graph, :mod:`.scenery_gen` fills the free space with
buildings, trees and poles, and :mod:`.convert` writes the town mapping (see its docstring for what is
kept and what is dropped: elevation is dropped, the simulator is planar). :mod:`.cache` converts on first
use and keeps the result under ``$COVLM_CACHE_DIR`` (default ``~/.cache/covlm_mj``) ``/towns/``.
"""

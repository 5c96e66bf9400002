"""The flow solver's rooms, one concept each, under the SPHTwoPhaseFlow facade.

========================  ==============================================================
module                    owns
========================  ==============================================================
``parameters``            validated parameters, their ranges, the closure mode
``domain``                periodic axes, walls, the bed at particle positions
``state``                 both phases' particle sets, ids, partners, pore pressures
``neighbour_lists``       the pair lists of a step and their smoothing-length bounds
``stage``                 heights, closure and explicit accelerations at one state
``interphase``            drag, Coulomb friction and Manning, integrated exactly
``integrator``            velocity Verlet and Runge-Kutta steps
``grid_output``           node fields from the particles (active nodes)
``timings``               wall-time accounts of the step's parts
========================  ==============================================================

See ``docs/architecture.md``.
"""

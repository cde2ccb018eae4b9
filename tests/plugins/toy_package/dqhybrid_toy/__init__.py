"""dqhybrid-toy: five components of dqhybrid from outside its tree (the plugin of docs/plugins.md).

Importing the package registers them: the entry point ``toy = "dqhybrid_toy"`` of the group
``dqhybrid.plugins`` names this module.
"""

from dqhybrid_toy import controller, experiment, measurement, plant, robot  # noqa: F401 - each registers itself

"""The studies wing: each module regenerates numbers, tables or figures of one docs page.

Studies import the library (robot, friction, trajectory, controllers, scenario, simulation,
gains, sweep engine); the library never imports a study. Each runs as
`python -m apfc.studies.NAME` or through an `apfc` command.
"""

"""A fleet in one greenhouse: the fleet_coordinator node (over picker_core.planning.fleet) and the fleet run
driver scripts/fleet.sh uses (picker_fleet.fleet_run)."""

# exo_watchdog (actuator-side watchdog) unit tests.
exo_add_unit_test(device_watchdog_test SOURCES watchdog_test.cpp LIBS exo_watchdog)

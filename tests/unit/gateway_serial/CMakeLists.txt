# exo_serial_link (termios + parser glue of exo-gateway) over in-process pty pairs.
exo_add_unit_test(gateway_serial_link_test SOURCES serial_link_test.cpp LIBS exo_serial_link util)

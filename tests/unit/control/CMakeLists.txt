# exo_control unit tests: one executable per feature.
exo_add_unit_test(control_admittance_test SOURCES admittance_test.cpp LIBS exo_control)
exo_add_unit_test(control_position_loop_test SOURCES position_loop_test.cpp LIBS exo_control)
exo_add_unit_test(control_modes_test SOURCES modes_test.cpp LIBS exo_control)
exo_add_unit_test(control_invalid_input_test SOURCES invalid_input_test.cpp LIBS exo_control)
exo_add_unit_test(control_config_test SOURCES config_test.cpp LIBS exo_control)
exo_add_unit_test(control_no_alloc_test SOURCES no_alloc_test.cpp LIBS exo_control)

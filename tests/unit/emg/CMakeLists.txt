# exo_emg unit tests: one executable per feature.
exo_add_unit_test(emg_butterworth_test SOURCES butterworth_test.cpp LIBS exo_emg)
exo_add_unit_test(emg_chain_test SOURCES chain_test.cpp LIBS exo_emg)
exo_add_unit_test(emg_gain_model_test SOURCES gain_model_test.cpp LIBS exo_emg)
exo_add_unit_test(emg_validity_test SOURCES validity_test.cpp LIBS exo_emg)
exo_add_unit_test(emg_config_test SOURCES config_test.cpp LIBS exo_emg)
exo_add_unit_test(emg_no_alloc_test SOURCES no_alloc_test.cpp LIBS exo_emg exo_test_allocation_counter)

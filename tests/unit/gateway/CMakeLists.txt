# exo_link_protocol (gateway/PROTOCOL.md) unit tests: one executable per feature.
exo_add_unit_test(gateway_link_crc_test SOURCES link_crc_test.cpp LIBS exo_link_protocol)
exo_add_unit_test(gateway_link_codec_test SOURCES link_codec_test.cpp LIBS exo_link_protocol)
exo_add_unit_test(gateway_link_units_test SOURCES link_units_test.cpp LIBS exo_link_protocol)
exo_add_unit_test(gateway_link_parser_test SOURCES link_parser_test.cpp LIBS exo_link_protocol)
exo_add_unit_test(gateway_link_parser_random_test SOURCES link_parser_random_test.cpp
  LIBS exo_link_protocol)
exo_add_unit_test(gateway_link_no_alloc_test SOURCES link_no_alloc_test.cpp
  LIBS exo_link_protocol exo_test_allocation_counter)
# The fuzz target's invariants over its seed corpus, with the project's compiler (gcc).
exo_add_unit_test(gateway_link_fuzz_corpus_test
  SOURCES link_fuzz_corpus_test.cpp ${PROJECT_SOURCE_DIR}/tests/fuzz/link_parser_fuzz.cpp
  LIBS exo_link_protocol)
target_compile_definitions(gateway_link_fuzz_corpus_test PRIVATE
  EXO_LINK_CORPUS_DIR="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/link_parser")

# exo_manifest (deployment manifest parser) unit tests.
exo_add_unit_test(exoctl_manifest_test SOURCES manifest_test.cpp LIBS exo_manifest)
target_compile_definitions(exoctl_manifest_test PRIVATE
  EXO_DEPLOY_DIR="${PROJECT_SOURCE_DIR}/deploy")

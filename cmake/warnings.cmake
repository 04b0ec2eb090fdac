# Warnings for the project's own targets (generated code gets exo_generated_options instead).
add_library(exo_warnings INTERFACE)
target_compile_options(exo_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast -Wcast-align)
if(EXO_WERROR)
  target_compile_options(exo_warnings INTERFACE -Werror)
endif()
if(EXO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

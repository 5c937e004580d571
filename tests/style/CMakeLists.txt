# Style (docs/CONVENTIONS.md): every tracked C++ source as clang-format writes it (.clang-format).
# clang-format comes from tools/bootstrap.sh; the check fails (never skips) without it.
add_test(NAME format_check COMMAND ${PROJECT_SOURCE_DIR}/tools/check-format.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(format_check PROPERTIES TIMEOUT 120 LABELS "style")

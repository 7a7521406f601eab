# The gallery (examples/, docs/gallery.md) and the tutorial (examples/tutorial/,
# docs/tutorial.md): every example rendered again through halfwayd and compared with its
# committed PNG within the tolerance stated in the script; a mismatch leaves
# expected | rendered | difference images in examples_diff/ of this build folder.
add_test(NAME examples
         COMMAND ${HALFWAY_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_examples.py
                 $<TARGET_FILE:halfwayd> ${CMAKE_CURRENT_BINARY_DIR}/examples_diff)
set_tests_properties(examples PROPERTIES LABELS ${halfway_test_tier} TIMEOUT 120)

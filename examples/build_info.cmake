# Run at build time (cmake -P) by the sdv_build_info_gen target: writes OUT from TEMPLATE with the
# checkout's commit. configure_file leaves OUT untouched when its text would not change, so only a
# new commit (or a change to the work tree's tracked files) recompiles build_info.cpp.
set(SDV_COMMIT "unknown (not a git checkout)")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} -C ${SOURCE_DIR} rev-parse --short HEAD
                  OUTPUT_VARIABLE _head OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc ERROR_QUIET)
  if(_rc EQUAL 0 AND _head)
    set(SDV_COMMIT "${_head}")
    execute_process(COMMAND ${GIT_EXECUTABLE} -C ${SOURCE_DIR} status --porcelain --untracked-files=no
                    OUTPUT_VARIABLE _dirty OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    if(_dirty)
      set(SDV_COMMIT "${_head} with uncommitted changes")
    endif()
  endif()
endif()
configure_file(${TEMPLATE} ${OUT} @ONLY)

include(RemapdpTesting)

# One folder per architectural area; each registers its own tests.
foreach(area core io geometry sim nn diffusion policy reliability control install)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()

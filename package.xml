<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>twolink_dynamics</name>
  <version>0.1.0</version>
  <description>
    Torque feedforward for the two-link arm of JAERI-M 89-219 (1989): bang-bang joint
    setpoints, closed-form Lagrange inverse dynamics split into inertial (ACC), centripetal
    (CENT), Coriolis (COR) and gravity (GRV) effects, and rosbag2 recording and replay.
  </description>
  <maintainer email="maintainers@twolink-dynamics.invalid">twolink_dynamics maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- sim_arm and closed_loop_study need MuJoCo (mujoco==4.0.1), which rosdep has no key
       for: it comes from pip (requirements.txt), e.g. pip install mujoco==4.0.1. -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- URDF arms: Pinocchio parses the URDF and holds the model (pip: pin==4.1.0); numba
       compiles the O(n) split (pip: numba==0.68.1) -->
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- rosbags (bag I/O) has no rosdep key: pip install rosbags==0.11.9 (requirements.txt) -->
  <!-- mcap (MCAP bag files) has no rosdep key: pip install mcap==1.6.0 (requirements.txt) -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

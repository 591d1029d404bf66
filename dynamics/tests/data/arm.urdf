<robot name="arm">
  <link name="root"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial></link>
  <joint name="mount" type="fixed"><parent link="root"/><child link="plate"/><origin xyz="0.1 0 0" rpy="0.3 0.2 0.1"/></joint>
  <link name="plate"><inertial><origin xyz="0 0.05 0" rpy="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0.0001" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial></link>
  <joint name="b_joint" type="continuous"><parent link="plate"/><child link="l1"/><origin xyz="0 0 0.2" rpy="0 0.5 0"/><axis xyz="0.3 0.4 0.5"/></joint>
  <link name="l1"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.01" iyz="0" izz="0.005"/></inertial></link>
  <joint name="a_joint" type="revolute"><parent link="root"/><child link="l2"/><origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/></joint>
  <link name="l2"><inertial><origin xyz="0 0.1 0" rpy="0 0 0"/><mass value="0.7"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.01"/></inertial></link>
  <joint name="tip_fixed" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0.2 0 0" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>

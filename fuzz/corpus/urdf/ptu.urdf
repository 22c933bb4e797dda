<robot name="ptu"><link name="base"/><link name="pan_link"/><link name="cam"/>
<joint name="pan" type="revolute"><parent link="base"/><child link="pan_link"/>
<origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="tilt" type="continuous"><parent link="pan_link"/><child link="cam"/>
<origin xyz="0.05 0 0" rpy="1.5707963 0 0"/><axis xyz="0 1 0"/><mimic joint="pan" multiplier="2"/></joint>
</robot>
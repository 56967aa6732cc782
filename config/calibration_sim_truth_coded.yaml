# scanner calibration (docs/design.md, "The calibration file"); metres, radians, pixels.
projector: coded
camera:
  width: 1920
  height: 1200
  fx: 2133.1058020477817
  fy: 2133.1058020477817
  cx: 959.5
  cy: 599.5
  distortion_model: plumb_bob
  distortion: [0, 0, 0, 0, 0]
port:
  type: flat
  normal: [0, 0, 1]
  distance_m: 0.01
  thickness_m: 0.012
  refractive_index_air: 1
  refractive_index_port: 1.49
  refractive_index_water: 1.333
lasers:
  - id: 0
    name: sheet_0
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.84837117430068121, 0, -0.52940188006436406]
      d: 0.4241855871503406
  - id: 1
    name: sheet_1
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.84991911845587209, 0, -0.5269131731919342]
      d: 0.42495955922793605
  - id: 2
    name: sheet_2
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.85145976198176498, 0, -0.52441994024441541]
      d: 0.42572988099088249
  - id: 3
    name: sheet_3
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.85299309164455073, 0, -0.52192220263816247]
      d: 0.42649654582227536
  - id: 4
    name: sheet_4
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.85451909427324502, 0, -0.51941998182822435]
      d: 0.42725954713662251
  - id: 5
    name: sheet_5
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.8560377567598012, 0, -0.51691329930815999]
      d: 0.4280188783799006
  - id: 6
    name: sheet_6
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.85754906605922288, 0, -0.51440217660985343]
      d: 0.42877453302961144
  - id: 7
    name: sheet_7
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.85905300918967575, 0, -0.51188663530332856]
      d: 0.42952650459483788
  - id: 8
    name: sheet_8
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.86054957323259984, 0, -0.50936669699656478]
      d: 0.43027478661629992
  - id: 9
    name: sheet_9
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.86203874533281988, 0, -0.50684238333531051]
      d: 0.43101937266640994
  - id: 10
    name: sheet_10
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.8635205126986556, 0, -0.50431371600289732]
      d: 0.4317602563493278
  - id: 11
    name: sheet_11
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.86499486260203218, 0, -0.50178071672005453]
      d: 0.43249743130101609
  - id: 12
    name: sheet_12
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.86646178237858906, 0, -0.49924340724472133]
      d: 0.43323089118929453
  - id: 13
    name: sheet_13
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.86792125942778897, 0, -0.49670180937186109]
      d: 0.43396062971389449
  - id: 14
    name: sheet_14
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.86937328121302626, 0, -0.49415594493327342]
      d: 0.43468664060651313
  - id: 15
    name: sheet_15
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.8708178352617344, 0, -0.49160583579740691]
      d: 0.4354089176308672
  - id: 16
    name: sheet_16
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.87225490916549286, 0, -0.48905150386917101]
      d: 0.43612745458274643
  - id: 17
    name: sheet_17
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.87368449058013453, 0, -0.48649297108974837]
      d: 0.43684224529006727
  - id: 18
    name: sheet_18
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.87510656722585101, 0, -0.483930259436406]
      d: 0.4375532836129255
  - id: 19
    name: sheet_19
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.87652112688729811, 0, -0.48136339092230646]
      d: 0.43826056344364905
  - id: 20
    name: sheet_20
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.87792815741370112, 0, -0.47879238759631887]
      d: 0.43896407870685056
  - id: 21
    name: sheet_21
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.87932764671895924, 0, -0.47621727154282978]
      d: 0.43966382335947962
  - id: 22
    name: sheet_22
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.88071958278174889, 0, -0.47363806488155302]
      d: 0.44035979139087444
  - id: 23
    name: sheet_23
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.88210395364562755, 0, -0.47105478976733989]
      d: 0.44105197682281377
  - id: 24
    name: sheet_24
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.88348074741913585, 0, -0.46846746838998882]
      d: 0.44174037370956792
  - id: 25
    name: sheet_25
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.88484995227590046, 0, -0.46587612297405501]
      d: 0.44242497613795023
  - id: 26
    name: sheet_26
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.88621155645473493, 0, -0.46328077577865906]
      d: 0.44310577822736746
  - id: 27
    name: sheet_27
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.88756554825974143, 0, -0.4606814490972963]
      d: 0.44378277412987072
  - id: 28
    name: sheet_28
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.88891191606041031, 0, -0.45807816525764472]
      d: 0.44445595803020516
  - id: 29
    name: sheet_29
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.89025064829172107, 0, -0.45547094662137377]
      d: 0.44512532414586053
  - id: 30
    name: sheet_30
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.89158173345424097, 0, -0.45285981558395177]
      d: 0.44579086672712048
  - id: 31
    name: sheet_31
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.89290516011422394, 0, -0.45024479457445388]
      d: 0.44645258005711197
  - id: 32
    name: sheet_32
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.89422091690370886, 0, -0.44762590605536928]
      d: 0.44711045845185443
  - id: 33
    name: sheet_33
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.89552899252061735, 0, -0.44500317252240823]
      d: 0.44776449626030868
  - id: 34
    name: sheet_34
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.89682937572885058, 0, -0.44237661650430876]
      d: 0.44841468786442529
  - id: 35
    name: sheet_35
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.89812205535838596, 0, -0.43974626056264365]
      d: 0.44906102767919298
  - id: 36
    name: sheet_36
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.89940702030537301, 0, -0.43711212729162569]
      d: 0.4497035101526865
  - id: 37
    name: sheet_37
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.90068425953222886, 0, -0.43447423931791462]
      d: 0.45034212976611443
  - id: 38
    name: sheet_38
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.90195376206773303, 0, -0.43183261930042205]
      d: 0.45097688103386652
  - id: 39
    name: sheet_39
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.90321551700712144, 0, -0.42918728993011712]
      d: 0.45160775850356072
  - id: 40
    name: sheet_40
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.9044695135121803, 0, -0.42653827392983146]
      d: 0.45223475675609015
  - id: 41
    name: sheet_41
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.90571574081133921, 0, -0.42388559405406429]
      d: 0.4528578704056696
  - id: 42
    name: sheet_42
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.9069541881997637, 0, -0.42122927308878666]
      d: 0.45347709409988185
  - id: 43
    name: sheet_43
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.90818484503944696, 0, -0.41856933385124578]
      d: 0.45409242251972348
  - id: 44
    name: sheet_44
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.90940770075930166, 0, -0.41590579918976911]
      d: 0.45470385037965083
  - id: 45
    name: sheet_45
    color: yellow
    wavelength_nm: 589
    plane:
      normal: [-0.91062274485525008, 0, -0.41323869198356794]
      d: 0.45531137242762504
  - id: 46
    name: sheet_46
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.91182996689031504, 0, -0.41056803514254131]
      d: 0.45591498344515752
  - id: 47
    name: sheet_47
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.91302935649470918, 0, -0.40789385160707853]
      d: 0.45651467824735459
  - id: 48
    name: sheet_48
    color: cyan
    wavelength_nm: 488
    plane:
      normal: [-0.91422090336592399, 0, -0.40521616434786256]
      d: 0.45711045168296199
  - id: 49
    name: sheet_49
    color: magenta
    wavelength_nm: 544
    plane:
      normal: [-0.91540459726881851, 0, -0.40253499636567286]
      d: 0.45770229863440925
  - id: 50
    name: sheet_50
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.91658042803570716, 0, -0.39985037069118728]
      d: 0.45829021401785358
  - id: 51
    name: sheet_51
    color: red
    wavelength_nm: 638
    plane:
      normal: [-0.917748385566447, 0, -0.39716231038478472]
      d: 0.4588741927832235
  - id: 52
    name: sheet_52
    color: blue
    wavelength_nm: 450
    plane:
      normal: [-0.91890845982852476, 0, -0.39447083853634685]
      d: 0.45945422991426238
  - id: 53
    name: sheet_53
    color: green
    wavelength_nm: 520
    plane:
      normal: [-0.92006064085714245, 0, -0.39177597826505955]
      d: 0.46003032042857123
rotor_T_camera:
  translation: [0.050000000000000003, 0.25, 0]
  quaternion_xyzw: [0.56098552679693103, -0.56098552679693092, 0.43045933457687935, -0.43045933457687935]
encoder_offset_rad: 0
